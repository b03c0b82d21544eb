/* hilsim fmu: the motor as a Co-Simulation FMU (FMI 3.0 or 2.0). */
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/hs_parse.h"
#include "cli.h"
#include "hilsim/config.h"
#include "hilsim/fmu.h"

static void usage(FILE *f)
{
	fprintf(f,
		"usage: hilsim fmu --out FILE.fmu [OPTIONS]\n\n"
		"Exports the motor bank as a Co-Simulation FMU: the same plant, bit for bit,\n"
		"that the HIL bench runs, for any FMI importer (FMPy, OpenModelica, Simulink\n"
		"with FMI Kit, Dymola; see docs/fmi.md). The FMU holds modelDescription.xml,\n"
		"binaries/x86_64-linux/hilsim_motor.so (FMI 3; binaries/linux64 for FMI 2)\n"
		"and resources/hilsim-motor.txt (the start values).\n\n"
		"options:\n"
		"  -m, --motor FILE|PRESET  motor config file or preset (default re30-48v)\n"
		"      --axes N             motor axes in the FMU, 1..16 (default 1)\n"
		"      --dt SECONDS         fixedInternalStepSize (default 1e-4); a communication\n"
		"                           step must be a whole multiple of it\n"
		"      --solver NAME        zoh | backward-euler | euler (default zoh)\n"
		"      --ignore-inductance  quasi-static model: take L_H as 0\n"
		"      --fmi 3|2            FMI version (default 3)\n"
		"  -o, --out FILE           the .fmu to write (required)\n"
		"  -h, --help               this text\n\n"
		"Imported back (hilsim sim --plant motor.fmu --map examples/fmi/motor-map.ini)\n"
		"it gives hilsim sim's trace byte for byte.\n"
		"The binary comes from the build (build/fmu/hilsim_motor.so) or the install\n"
		"(PREFIX/lib/hilsim/hilsim_motor.so); HILSIM_FMU_BINARY names another.\n"
		"exit codes: 0 written, 1 write failure, 2 usage or configuration error\n");
}

/* The motor FMU binary: $HILSIM_FMU_BINARY, beside the build's hilsim, or
 * installed. */
static bool find_binary(char *out, size_t cap)
{
	const char *env = getenv("HILSIM_FMU_BINARY");
	if (env && *env) {
		snprintf(out, cap, "%s", env);
		return true;
	}
	char dir[PATH_MAX - 64];
	if (!hs_exe_dir(dir, sizeof dir))
		return false;
	const char *cands[] = {"%s/fmu/hilsim_motor.so",
			       "%s/../" HS_INSTALL_LIBDIR "/hilsim/hilsim_motor.so"};
	for (size_t k = 0; k < 2; k++) {
		if (snprintf(out, cap, cands[k], dir) >= (int)cap)
			continue;
		if (access(out, R_OK) == 0)
			return true;
	}
	return false;
}

int hs_cmd_fmu(int argc, char **argv)
{
	enum { O_AXES = 300, O_DT, O_SOLVER, O_NOL, O_FMI, O_HELP };
	static const struct option longs[] = {{"motor", required_argument, 0, 'm'},
					      {"axes", required_argument, 0, O_AXES},
					      {"dt", required_argument, 0, O_DT},
					      {"solver", required_argument, 0, O_SOLVER},
					      {"ignore-inductance", no_argument, 0, O_NOL},
					      {"fmi", required_argument, 0, O_FMI},
					      {"out", required_argument, 0, 'o'},
					      {"help", no_argument, 0, O_HELP},
					      {0, 0, 0, 0}};
	const char *motor = "re30-48v", *out = NULL;
	hs_fmu_export_opts o = {
	    .n_axes = 1, .solver = HS_SOLVER_ZOH, .dt_s = 1e-4, .fmi_version = 3};
	bool no_l = false;
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "m:o:", longs, NULL)) != -1) {
		switch (c) {
		case 'm': motor = optarg; break;
		case 'o': out = optarg; break;
		case O_AXES:
			if (!hs_opt_u64("fmu", "--axes", optarg, 1, 16, &u))
				return hs_usage_error("fmu");
			o.n_axes = (unsigned)u;
			break;
		case O_DT:
			if (!hs_opt_double("fmu", "--dt", optarg, 1e-7, 10, &o.dt_s))
				return hs_usage_error("fmu");
			break;
		case O_SOLVER:
			if (hs_solver_from_name(optarg, &o.solver)) {
				fprintf(stderr, "hilsim fmu: --solver '%s': zoh or euler\n",
					optarg);
				return hs_usage_error("fmu");
			}
			break;
		case O_NOL: no_l = true; break;
		case O_FMI:
			if (strcmp(optarg, "2") && strcmp(optarg, "3")) {
				fprintf(stderr, "hilsim fmu: --fmi '%s': 2 or 3\n", optarg);
				return hs_usage_error("fmu");
			}
			o.fmi_version = optarg[0] - '0';
			break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("fmu");
		}
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim fmu: unexpected argument '%s'\n", argv[optind]);
		return hs_usage_error("fmu");
	}
	if (!out) {
		fprintf(stderr, "hilsim fmu: --out FILE.fmu is required\n");
		return hs_usage_error("fmu");
	}
	hs_motor_params mp;
	hs_err e;
	if (hs_motor_load(motor, &mp, &e)) {
		fprintf(stderr, "hilsim fmu: %s\n", e.msg);
		return HS_EXIT_USAGE;
	}
	if (no_l)
		mp.L_H = 0.0;
	char so[PATH_MAX];
	if (!find_binary(so, sizeof so)) {
		fprintf(stderr, "hilsim fmu: the FMU binary hilsim_motor.so is not beside this "
				"hilsim nor installed (set HILSIM_FMU_BINARY)\n");
		return HS_EXIT_USAGE;
	}
	o.motor = &mp;
	o.so_path = so;
	o.motor_name = motor;
	hs_status st = hs_fmu_export(&o, out, &e);
	if (st) {
		fprintf(stderr, "hilsim fmu: %s\n", e.msg);
		return st == HS_ERR_IO ? HS_EXIT_FAIL : HS_EXIT_USAGE;
	}
	fprintf(stderr, "hilsim fmu: wrote %s (FMI %d.0 Co-Simulation, %u %s, %s, dt %g s)\n", out,
		o.fmi_version, o.n_axes, o.n_axes == 1 ? "axis" : "axes", hs_solver_name(o.solver),
		o.dt_s);
	return HS_EXIT_OK;
}
