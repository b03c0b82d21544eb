/* hilsim: the command dispatcher. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "hilsim/canlink.h"
#include "hilsim/fmu_plant.h"
#include "hilsim/pil.h"
#include "hilsim/proto.h"

typedef struct command {
	const char *name;
	int (*run)(int argc, char **argv);
	const char *summary;
} command;

static const command commands[] = {
    {"sim", hs_cmd_sim, "simulate the motor offline (MIL) or paced in real time, to a CSV trace"},
    {"latency", hs_cmd_latency, "measure this machine's real-time floor (cyclictest-style flags)"},
    {"run", hs_cmd_run, "the HIL server: play the motor for an ECU over UDP, serial or CAN"},
    {"demo", hs_cmd_demo,
     "closed-loop demo: hilsim run + hilsim-ecu over UDP or CAN (or the PIL firmware)"},
    {"campaign", hs_cmd_campaign,
     "campaigns: scenarios x grids x seeded draws, on a pool, GNU parallel or Slurm"},
    {"pil", hs_cmd_pil, "processor-in-the-loop: the reference ECU as STM32F405 firmware in QEMU"},
    {"test", hs_cmd_test, "run scenario files: faults, assertions, JUnit XML, plots"},
    {"replay", hs_cmd_replay, "replay a recorded session (run --record) offline, bit-exact"},
    {"excite", hs_cmd_excite,
     "write duty profiles for identification (PRBS, chirp, multisine, steps)"},
    {"identify", hs_cmd_identify, "estimate motor parameters from a logged run; write a config"},
    {"fmu", hs_cmd_fmu, "export the motor as an FMI 3.0 / 2.0 Co-Simulation FMU"},
};

static void usage(FILE *f)
{
	fprintf(f, "usage: hilsim COMMAND [OPTIONS]\n\n"
		   "hilsim is a hardware-in-the-loop DC motor plant simulator.\n\ncommands:\n");
	for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
		fprintf(f, "  %-10s %s\n", commands[k].name, commands[k].summary);
	fprintf(f, "\n'hilsim COMMAND --help' (or -h) describes each command; 'hilsim --version'\n"
		   "says which this is.\n"
		   "Exit codes: 0 ok, 1 runtime failure, 2 usage or configuration error, 3\n"
		   "inconclusive (a real-time run whose host did not keep time: test, demo,\n"
		   "campaign run).\n");
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return HS_EXIT_USAGE;
	}
	if (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0 ||
	    strcmp(argv[1], "help") == 0) {
		usage(stdout);
		return HS_EXIT_OK;
	}
	if (strcmp(argv[1], "--version") == 0 || strcmp(argv[1], "version") == 0) {
		printf("hilsim " HS_VERSION_STRING " (wire protocol %u)\n", HS_PROTO_VERSION);
		return HS_EXIT_OK;
	}
	/* -h is help for every command (and --histogram the histogram) */
	for (int k = 2; k < argc && strcmp(argv[k], "--") != 0; k++)
		if (strcmp(argv[k], "-h") == 0)
			argv[k] = "--help";
	/* the parts this program links, into the core's tables */
	hs_fmi_register();
	hs_can_register();
	hs_pil_register();
	for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
		if (strcmp(argv[1], commands[k].name) == 0)
			return commands[k].run(argc - 1, argv + 1);
	fprintf(stderr, "hilsim: unknown command '%s'\n\n", argv[1]);
	usage(stderr);
	return HS_EXIT_USAGE;
}
