/* hilsim-ecu: the reference ECU. A PID speed controller of the kind motor
 * firmware runs, talking to hilsim only over the wire:
 *
 *   speed   from the encoder count difference between two replies over
 *           the sim-time difference (as firmware with a timestamped
 *           capture does), wrap-aware for the counter width, then a
 *           first-order low-pass filter
 *   PID     on the filtered speed in rad/s, derivative on the measurement,
 *           output clamped to the duty range, conditional integration as
 *           anti-windup (the integrator stops while the output is
 *           saturated in the direction of the error)
 *   safety  optional, as firmware has: stall detection (duty demanded but
 *           the encoder does not move for --stall-ms: latch a fault, duty 0)
 *           and a current limit folding the duty back (--current-limit, on
 *           the reply's current telemetry, standing in for a shunt)
 *   pacing  its own fixed period on CLOCK_MONOTONIC absolute deadlines, or
 *           --lockstep: send, wait for the reply, repeat, as fast as
 *           hilsim answers
 */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "ecu_port.h"
#include "hilsim/ctl.h"
#include "hilsim/profile.h"
#include "hilsim/units.h"

static void usage(FILE *f)
{
	fprintf(
	    f,
	    "usage: hilsim-ecu [OPTIONS]\n\n"
	    "The reference ECU: a PID speed controller that drives hilsim over the wire.\n\n"
	    "options:\n"
	    "  -l, --link SPEC        udp:ADDR:PORT, serial:/dev/TTY[:BAUD] or can:IFACE\n"
	    "                         (default udp:127.0.0.1:47800)\n"
	    "      --dbc FILE         can: the CAN matrix (DBC)\n"
	    "      --map FILE         can: which signals carry the duties and the counts\n"
	    "                         (docs/can.md); give --cpr, --counter-bits, --axes\n"
	    "                         and --bipolar as the motor has them (no INFO on CAN)\n"
	    "      --e2e-limit N      can: after N frames that fail E2E (CRC or a stuck\n"
	    "                         counter) go to the safe state: duty 0, latched\n"
	    "                         (default 10)\n"
	    "      --rx-timeout-ms N  can: no counts frame for N ms (once one came): the\n"
	    "                         safe state too (default 50)\n"
	    "  -i, --period US        control period in us (default 1000)\n"
	    "  -s, --setpoint LIST    setpoint profile in rpm: T=RPM steps to RPM at T s,\n"
	    "                         T~RPM ramps to RPM, reaching it at T s; comma-separated\n"
	    "                         (default \"0=0,0.1=3000,0.9=6000,1.7=1500\")\n"
	    "      --setpoint-file F  the same as a CSV with columns t_s,rpm[,ramp]\n"
	    "  -T, --duration S       run this long (default: last setpoint + 0.8 s)\n"
	    "      --kp K             proportional gain, duty per rad/s (default 4.9e-4)\n"
	    "      --ki K             integral gain, duty per rad (default 0.168)\n"
	    "      --kd K             derivative gain, duty per rad/s^2 (default 0)\n"
	    "      --lpf-hz F         speed filter cut-off (default 150)\n"
	    "      --axes N           drive N axes, one controller each, all on the same\n"
	    "                         setpoint (default: from hilsim's INFO, else 1; --log\n"
	    "                         shows axis 0)\n"
	    "      --cpr N            encoder counts per revolution (default: from INFO,\n"
	    "                         else 2000)\n"
	    "      --counter-bits N   encoder counter width 16, 32, 64 (default: from INFO,\n"
	    "                         else 32)\n"
	    "      --bipolar          duty range -1..1 (default: from INFO, else 0..1)\n"
	    "      --no-hello         do not ask hilsim for its INFO at start (HELLO)\n"
	    "      --stall-ms N       stall detection: |duty| > 0.1 and no encoder count\n"
	    "                         change for N ms latches a fault and cuts the duty\n"
	    "                         to 0 (default 0: off)\n"
	    "      --current-limit A  when |current| exceeds A, lower the duty limit in\n"
	    "                         proportion (anti-windup holds the integrator);\n"
	    "                         reply telemetry stands in for a shunt (default 0: off)\n"
	    "      --float            run the control law in single-precision float, as\n"
	    "                         the PIL firmware does (default: double)\n"
	    "      --lockstep         no pacing: one command, one reply, repeat (on CAN: the\n"
	    "                         reply is the frame with axis 0's counts)\n"
	    "      --timeout-ms N     lockstep: how long to wait for a reply (default 1000;\n"
	    "                         the first, while the session starts: 2000 at least)\n"
	    "      --no-phase-align   paced: keep the cycle's phase as it starts (default:\n"
	    "                         once, early, move it so that replies come mid-period,\n"
	    "                         not at the deadline's edge, where half come stale)\n"
	    "      --log FILE         CSV: t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n"
	    "                         (t_s: the ECU's time; sim_t_s: hilsim's sim time in\n"
	    "                         the newest reply, -1 before the first)\n"
	    "      --reply-log FILE   every reply frame in hex, one per line (byte-exact; UDP\n"
	    "                         and serial: on CAN, candump shows the frames)\n"
	    "  -p, --priority N       run the control loop at SCHED_FIFO N\n"
	    "  -q, --quiet            no summary\n"
	    "      --version          the version and the wire protocol's\n"
	    "  -h, --help             this text\n\n"
	    "The defaults are tuned for the re30-48v preset: a PI loop with its zero on\n"
	    "the mechanical pole (Ki/Kp = 1/tau_m) and a 150 rad/s crossover.\n"
	    "exit codes: 0 ok, 1 link failure (no replies), 2 usage\n");
}

volatile sig_atomic_t ecu_stop;
static void on_signal(int s)
{
	(void)s;
	ecu_stop = 1;
}

static bool num(const char *flag, const char *s, double lo, double hi, double *out)
{
	char *end;
	double v = strtod(s, &end);
	if (end == s || *end || !isfinite(v) || v < lo || v > hi) {
		fprintf(stderr, "hilsim-ecu: %s '%s': must be a number in [%g, %g]\n", flag, s, lo,
			hi);
		return false;
	}
	*out = v;
	return true;
}

enum {
	O_SPF = 300,
	O_KP,
	O_KI,
	O_KD,
	O_LPF,
	O_CPR,
	O_BITS,
	O_BIP,
	O_LOCK,
	O_TMO,
	O_LOG,
	O_RLOG,
	O_STALL,
	O_AXES,
	O_NOHELLO,
	O_ILIM,
	O_FLOAT,
	O_DBC,
	O_MAP,
	O_E2E,
	O_RXTMO,
	O_NOALIGN,
	O_HELP,
	O_VERSION
};
static const struct option longs[] = {{"link", required_argument, 0, 'l'},
				      {"period", required_argument, 0, 'i'},
				      {"setpoint", required_argument, 0, 's'},
				      {"setpoint-file", required_argument, 0, O_SPF},
				      {"duration", required_argument, 0, 'T'},
				      {"kp", required_argument, 0, O_KP},
				      {"ki", required_argument, 0, O_KI},
				      {"kd", required_argument, 0, O_KD},
				      {"lpf-hz", required_argument, 0, O_LPF},
				      {"cpr", required_argument, 0, O_CPR},
				      {"counter-bits", required_argument, 0, O_BITS},
				      {"bipolar", no_argument, 0, O_BIP},
				      {"lockstep", no_argument, 0, O_LOCK},
				      {"float", no_argument, 0, O_FLOAT},
				      {"timeout-ms", required_argument, 0, O_TMO},
				      {"log", required_argument, 0, O_LOG},
				      {"reply-log", required_argument, 0, O_RLOG},
				      {"stall-ms", required_argument, 0, O_STALL},
				      {"axes", required_argument, 0, O_AXES},
				      {"no-hello", no_argument, 0, O_NOHELLO},
				      {"no-phase-align", no_argument, 0, O_NOALIGN},
				      {"current-limit", required_argument, 0, O_ILIM},
				      {"dbc", required_argument, 0, O_DBC},
				      {"map", required_argument, 0, O_MAP},
				      {"e2e-limit", required_argument, 0, O_E2E},
				      {"rx-timeout-ms", required_argument, 0, O_RXTMO},
				      {"priority", required_argument, 0, 'p'},
				      {"quiet", no_argument, 0, 'q'},
				      {"help", no_argument, 0, O_HELP},
				      {"version", no_argument, 0, O_VERSION},
				      {0, 0, 0, 0}};

/* One option c (longs[li] when long) into o: 0 taken, -1 bad (said), 1
 * --help (printed). */
static int parse_option(int c, int li, ecu_opts *o)
{
	hs_err err;
	double v;
	switch (c) {
	case 'l': o->link = optarg; break;
	case 'i':
		if (!num("--period", optarg, 20, 1e6, &v))
			return -1;
		o->period_s = v * 1e-6;
		break;
	case 's': o->setpoint = optarg; break;
	case O_SPF: o->setpoint_file = optarg; break;
	case 'T':
		if (!num("--duration", optarg, 0, 1e7, &o->duration_s))
			return -1;
		break;
	case O_AXES:
		if (!num("--axes", optarg, 1, HS_PROTO_MAX_AXES, &v) || v != floor(v)) {
			fprintf(stderr, "hilsim-ecu: --axes '%s': a whole number 1..%u\n", optarg,
				HS_PROTO_MAX_AXES);
			return -1;
		}
		o->ctl.axes = (unsigned)v;
		o->axes_given = true;
		break;
	case O_KP:
	case O_KI:
	case O_KD:
	case O_LPF:
	case O_STALL:
	case O_ILIM:
	case O_CPR:
	case O_BITS:
	case O_BIP: {
		char flag[32];
		snprintf(flag, sizeof flag, "--%s", longs[li].name);
		if (hs_ctl_set_flag(&o->ctl, flag, c == O_BIP ? NULL : optarg, &err)) {
			fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
			return -1;
		}
		o->cpr_given |= c == O_CPR;
		o->bits_given |= c == O_BITS;
		o->bipolar_given |= c == O_BIP;
		break;
	}
	case O_NOHELLO: o->no_hello = true; break;
	case O_NOALIGN: o->no_phase_align = true; break;
	case O_LOCK: o->lockstep = true; break;
	case O_FLOAT: o->single = true; break;
	case O_TMO:
		if (!num("--timeout-ms", optarg, 1, 1e7, &v))
			return -1;
		o->timeout_ms = (int)v;
		break;
	case O_LOG: o->log = optarg; break;
	case O_DBC: o->dbc = optarg; break;
	case O_MAP: o->map = optarg; break;
	case O_E2E:
		if (!num("--e2e-limit", optarg, 1, 1e9, &v) || v != floor(v))
			return -1;
		o->e2e_limit = (unsigned)v;
		break;
	case O_RXTMO:
		if (!num("--rx-timeout-ms", optarg, 1, 1e7, &v) || v != floor(v))
			return -1;
		o->rx_timeout_ms = (unsigned)v;
		break;
	case O_RLOG: o->reply_log = optarg; break;
	case 'p':
		if (!num("--priority", optarg, 1, 99, &v))
			return -1;
		o->priority = (int)v;
		break;
	case 'q': o->quiet = true; break;
	case 'h':
	case O_HELP: usage(stdout); return 1;
	case O_VERSION:
		printf("hilsim-ecu " HS_VERSION_STRING " (wire protocol %u)\n", HS_PROTO_VERSION);
		return 1;
	default: return -1;
	}
	return 0;
}

static int parse(int argc, char **argv, ecu_opts *o)
{
	hs_ctl_cfg d; /* the law's own defaults: one set for every ECU that runs it */
	hs_ctl_cfg_defaults(&d);
	*o = (ecu_opts){.link = "udp:127.0.0.1:47800",
			.setpoint = "0=0,0.1=3000,0.9=6000,1.7=1500",
			.period_s = d.period_s,
			.duration_s = -1,
			.ctl = d,
			.e2e_limit = 10,
			.rx_timeout_ms = 50,
			.timeout_ms = 1000};
	int c;
	int li = -1;
	while ((c = getopt_long(argc, argv, "l:i:s:T:p:qh", longs, &li)) != -1) {
		int rc = parse_option(c, li, o);
		if (rc)
			return rc;
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim-ecu: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	return 0;
}

/* The law in the arithmetic asked for: double, or float as on the target. */
typedef struct law {
	bool single;
	hs_ctl d;
	hs_ctlf f;
	float *sp_t, *sp_v; /* the setpoint profile in float */
	size_t sp_cursor;
} law;

static hs_status law_init(law *w, const hs_ctl_cfg *cfg, const hs_profile *sp, bool single,
			  hs_err *err)
{
	*w = (law){.single = single};
	if (!single)
		return hs_ctl_init(&w->d, cfg, err);
	w->sp_t = malloc((sp->n + 1) * sizeof *w->sp_t);
	w->sp_v = malloc((sp->n + 1) * sizeof *w->sp_v);
	if (!w->sp_t || !w->sp_v)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	for (size_t k = 0; k < sp->n; k++) {
		w->sp_t[k] = (float)sp->t_s[k];
		w->sp_v[k] = (float)sp->value[k];
	}
	return hs_ctlf_init(&w->f, cfg, err);
}

static void law_free(law *w)
{
	free(w->sp_t);
	free(w->sp_v);
}

static double law_setpoint_rpm(law *w, const hs_profile *sp, double t)
{
	return w->single ? (double)hs_ctlf_setpoint_at(w->sp_t, w->sp_v, sp->ramp, sp->n,
						       (float)sp->before, &w->sp_cursor, (float)t)
			 : hs_profile_at(sp, &w->sp_cursor, t);
}

static void law_take(law *w, const hs_reply *r)
{
	if (w->single)
		hs_ctlf_take_reply(&w->f, r);
	else
		hs_ctl_take_reply(&w->d, r);
}

static uint32_t law_compute(law *w, double sp_rad_s, bool last, double *duty)
{
	if (!w->single)
		return hs_ctl_compute(&w->d, sp_rad_s, last, duty);
	float df[HS_PROTO_MAX_AXES];
	uint32_t latched = hs_ctlf_compute(&w->f, (float)sp_rad_s, last, df);
	for (unsigned a = 0; a < w->f.cfg.axes; a++)
		duty[a] = df[a];
	return latched;
}

/* What the log shows of axis 0. */
static void law_axis0(const law *w, double *sim_t_s, double *speed_rad_s, int64_t *count,
		      double *still_s, unsigned a)
{
	bool have = w->single ? w->f.have_prev : w->d.have_prev;
	uint64_t ns = w->single ? w->f.prev_sim_ns : w->d.prev_sim_ns;
	*sim_t_s = have ? (double)ns * 1e-9 : -1.0;
	*speed_rad_s = w->single ? (double)w->f.ax[0].speed_f : w->d.ax[0].speed_f;
	*count = !have ? 0 : w->single ? w->f.ax[0].prev_count : w->d.ax[0].prev_count;
	*still_s = w->single ? (double)w->f.ax[a].still_s : w->d.ax[a].still_s;
}

/* The one control loop, on either port: this cycle's reply taken, the law
 * computed (duty 0 while the port's supervision holds the safe state), the
 * command sent, the log line written. Returns the exit code. */
static int run(const ecu_opts *o, const ecu_port *p, law *ctl, const hs_profile *sp, FILE *log)
{
	const uint64_t n_cycles = (uint64_t)llround(o->duration_s / o->period_s);
	const long period_ns = (long)llround(o->period_s * 1e9);
	double duty[HS_PROTO_MAX_AXES] = {0};
	hs_reply r = {.n_axes = (uint8_t)o->ctl.axes};
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	if (o->lockstep) /* the first command goes out before any reply */
		p->first(p->ctx, duty);
	for (uint64_t k = 0; k <= n_cycles && !ecu_stop; k++) {
		double t = (double)k * o->period_s;
		next.tv_nsec += period_ns;
		while (next.tv_nsec >= 1000000000) {
			next.tv_nsec -= 1000000000;
			next.tv_sec++;
		}
		int fresh = p->wait(p->ctx, k, &next, &r);
		if (fresh < 0)
			break;
		if (fresh)
			law_take(ctl, &r);
		bool safe = p->safe && p->safe(p->ctx, k, t);
		double sp_rpm = law_setpoint_rpm(ctl, sp, t);
		uint32_t latched = law_compute(ctl, sp_rpm * HS_TWO_PI / 60.0, k == n_cycles, duty);
		double sim_t, speed, still;
		int64_t count;
		for (unsigned a = 0; a < o->ctl.axes && !o->quiet; a++)
			if (latched & (1u << a)) {
				law_axis0(ctl, &sim_t, &speed, &count, &still, a);
				fprintf(
				    stderr,
				    "hilsim-ecu: t = %.3f s: axis %u: encoder stalled for %.0f ms: "
				    "fault latched, duty 0\n",
				    t, a, still * 1e3);
			}
		if (safe)
			for (unsigned a = 0; a < HS_PROTO_MAX_AXES; a++)
				duty[a] = 0.0;
		p->send(p->ctx, duty, k);
		if (log) {
			law_axis0(ctl, &sim_t, &speed, &count, &still, 0);
			fprintf(log, "%.6f,%.6f,%.3f,%.3f,%.6f,%" PRId64 ",%u\n", t, sim_t, sp_rpm,
				speed * 60.0 / HS_TWO_PI, duty[0], count, r.status);
		}
	}
	return p->finish(p->ctx) ? 0 : 1;
}

/* SCHED_FIFO and locked memory for -p; a refusal is said, and the loop runs
 * as it can. */
static void realtime(const ecu_opts *o)
{
	if (!o->priority)
		return;
	struct sched_param sp = {.sched_priority = o->priority};
	if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
		fprintf(stderr, "hilsim-ecu: SCHED_FIFO %d: %s (running SCHED_OTHER)\n",
			o->priority, strerror(errno));
	if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
		fprintf(stderr, "hilsim-ecu: mlockall: %s\n", strerror(errno));
}

int main(int argc, char **argv)
{
	ecu_opts o;
	int rc = parse(argc, argv, &o);
	if (rc)
		return rc > 0 ? 0 : 2;
	hs_profile sp;
	hs_err err;
	hs_status st = o.setpoint_file
			   ? hs_profile_load_csv(o.setpoint_file, "t_s", "rpm", &sp, &err)
			   : hs_profile_parse(o.setpoint, &sp, &err);
	if (st) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		return 2;
	}
	if (o.duration_s < 0)
		o.duration_s = hs_profile_end_s(&sp) + 0.8;
	/* the port first: the wire's INFO may set the encoder and the axes */
	/* the first kind that takes the link; the wire takes the rest */
	static const ecu_port_kind *const kinds[] = {&ecu_port_can, &ecu_port_wire};
	size_t kind = 0;
	while (!kinds[kind]->takes(o.link))
		kind++;
	ecu_port port;
	if (!kinds[kind]->open(&o, &port)) {
		hs_profile_free(&sp);
		return 2;
	}
	FILE *log = o.log ? fopen(o.log, "w") : NULL;
	law ctl = {0};
	o.ctl.period_s = o.period_s;
	rc = 2;
	if (o.log && !log)
		fprintf(stderr, "hilsim-ecu: cannot open %s for writing: %s\n", o.log,
			strerror(errno));
	else if (law_init(&ctl, &o.ctl, &sp, o.single, &err))
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
	else
		rc = -1;
	if (rc < 0) {
		if (log)
			fprintf(log, "t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n");
		struct sigaction sa = {.sa_handler = on_signal};
		sigemptyset(&sa.sa_mask);
		sigaction(SIGINT, &sa, NULL);
		sigaction(SIGTERM, &sa, NULL);
		realtime(&o);
		rc = run(&o, &port, &ctl, &sp, log);
	}
	law_free(&ctl);
	if (log)
		fclose(log);
	port.close(port.ctx);
	hs_profile_free(&sp);
	return rc;
}
