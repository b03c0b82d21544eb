/* Shared pieces of the hilsim command-line programs. */
#ifndef HS_CLI_H
#define HS_CLI_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

/* Exit codes of every hilsim command. */
/* 3: inconclusive (host): the host lost the time a run needed, and no run
 * failed for a reason of the ECU's (hilsim test, hilsim campaign). */
enum { HS_EXIT_OK = 0, HS_EXIT_FAIL = 1, HS_EXIT_USAGE = 2, HS_EXIT_INCONCLUSIVE = 3 };

/* Each sub-command: argv[0] is the command's name. Returns an exit code. */
int hs_cmd_sim(int argc, char **argv);
int hs_cmd_latency(int argc, char **argv);
int hs_cmd_run(int argc, char **argv);
int hs_cmd_demo(int argc, char **argv);
int hs_cmd_pil(int argc, char **argv);
int hs_cmd_campaign(int argc, char **argv);
/* hilsim campaign report OUT (cli_campaign_report.c): 0 all passed, 1 not. */
int campaign_report(const char *out);
int hs_cmd_replay(int argc, char **argv);
int hs_cmd_test(int argc, char **argv);
int hs_cmd_identify(int argc, char **argv);
int hs_cmd_excite(int argc, char **argv);
int hs_cmd_fmu(int argc, char **argv);

/* Option value parsers: on a bad value they print
 * "hilsim CMD: --flag 'value': must be ..." to stderr and return false. */
bool hs_opt_double(const char *cmd, const char *flag, const char *s, double lo, double hi,
		   double *out);
bool hs_opt_u64(const char *cmd, const char *flag, const char *s, uint64_t lo, uint64_t hi,
		uint64_t *out);
/* One of two words: *second says which (left alone on an error). */
bool hs_opt_pick(const char *cmd, const char *flag, const char *s, const char *first,
		 const char *second, bool *is_second);

/* Prints "hilsim CMD: try 'hilsim CMD --help'" and returns HS_EXIT_USAGE. */
int hs_usage_error(const char *cmd);

/* hilsim-ecu counts time from its own start, the plant from the server's.
 * From the ECU's --log (columns t_s, sim_t_s): the median of sim_t_s - t_s,
 * which maps ECU time onto plant time to within a period; *end_s gets the
 * ECU's last time. 0 if the log cannot be read (message printed). */
double hs_cli_ecu_offset(const char *ecu_csv, double *end_s);

/* Runs gnuplot on a script with an argument vector (no shell ever sees a
 * path or a name); its stderr goes to /dev/null. True if it exited 0. */
bool hs_cli_gnuplot(const char *script);
/* The one way a string reaches a gnuplot script: s as a gnuplot string
 * expression, quotes and all. Single-quoted, where gnuplot substitutes no
 * backquote and reads a backslash as itself; a ' is doubled, and a control
 * character (a newline would end the command) is spliced in as a
 * double-quoted octal escape, 'a'."\012".'b'. So any name (a folder, a
 * scenario, an assertion) is text in the plot and never a command. */
void hs_cli_gp_str(FILE *f, const char *s);
/* Writes DIR/FILE as a gnuplot string expression: DIR through
 * hs_cli_gp_str, FILE a fixed name of the caller's (no quote in it). */
void hs_cli_gp_path(FILE *f, const char *dir, const char *file);
/* One plot element per axis of DIR/FILE, a trace whose rows are n_axes to a
 * step (axis 0, 1, ...): "PATH every N::1+a using USING with lines title
 * 'TITLE[, axis a]'", joined by ", " (one axis: no axis in the title). */
void hs_cli_gp_axes(FILE *f, const char *dir, const char *file, unsigned n_axes, const char *using,
		    const char *title);

/* Seconds on CLOCK_MONOTONIC, for progress displays. */
double hs_now_s(void);

#endif
