# Folder names an attacker or a careless user gives, for the tests that
# pass them to hilsim (sourced). Each would run a command, split a word, or
# start a pattern or an option if any program re-read it: every command
# creates a file named pwned* in the folder it runs in.
nl='
'
# shell: $(), backquotes, ;, quotes, a space; sbatch: %a, %%; QEMU: commas
hostile1='a b;c'"'"'d"e$(touch pwned1)f`touch pwned2`g%a%%h,i'
# gnuplot: a newline ends its command; then a system call and a comment
hostile2="x${nl}system \"touch pwned3\"${nl}#,addr=0x0,y"
# a backslash (sbatch: then no pattern at all), a tab, a lone %
hostile3='-z\q	r%j'"${nl}"'$(touch pwned4)'
