# A counts-only log from a `hilsim sim` trace: t_s, duty, voltage_V, the
# current with Gaussian noise of relative size `rel` (awk's generator seeded
# with `seed`, Box-Muller), and counts.
# usage: awk -F, -v OFS=, -v seed=S -v rel=0.01 -f noisy_counts_log.awk TRACE.csv
BEGIN { srand(seed) }
NR == 1 { print "t_s,duty,voltage_V,current_A,counts"; next }
{
	u1 = rand(); u2 = rand()
	if (u1 < 1e-12) u1 = 1e-12
	z = sqrt(-2 * log(u1)) * cos(6.283185307179586 * u2)
	print $1, $2, $3, $4 * (1 + rel * z), $8
}
