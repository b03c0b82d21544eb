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

#include "hilsim/canlink.h"
#include "hilsim/ctl.h"
#include "hilsim/ecu.h"
#include "hilsim/profile.h"
#include "hilsim/socketcan.h"
#include "hilsim/stats.h"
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
	    "      --timeout-ms N     lockstep: how long to wait for a reply (default 1000)\n"
	    "      --no-phase-align   paced: keep the cycle's phase as it starts (default:\n"
	    "                         once, early, move it so that replies come mid-period,\n"
	    "                         not at the deadline's edge, where half come stale)\n"
	    "      --log FILE         CSV: t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n"
	    "                         (t_s: the ECU's time; sim_t_s: hilsim's sim time in\n"
	    "                         the newest reply, -1 before the first)\n"
	    "      --reply-log FILE   every reply frame in hex, one per line (byte-exact)\n"
	    "  -p, --priority N       run the control loop at SCHED_FIFO N\n"
	    "  -q, --quiet            no summary\n"
	    "      --help             this text\n\n"
	    "The defaults are tuned for the re30-48v preset: a PI loop with its zero on\n"
	    "the mechanical pole (Ki/Kp = 1/tau_m) and a 150 rad/s crossover.\n"
	    "exit codes: 0 ok, 1 link failure (no replies), 2 usage\n");
}

typedef struct ecu_opts {
	const char *link, *setpoint, *setpoint_file, *log, *reply_log, *dbc, *map;
	unsigned e2e_limit, rx_timeout_ms;
	double period_s, duration_s;
	hs_ctl_cfg ctl; /* the controller flags (hs_ctl_set_flag), period_s set after parsing */
	bool cpr_given, bits_given, axes_given, bipolar_given, no_hello;
	bool lockstep, quiet, single, no_phase_align;
	int timeout_ms, priority;
} ecu_opts;

static volatile sig_atomic_t stop;
static void on_signal(int s)
{
	(void)s;
	stop = 1;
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

static int parse(int argc, char **argv, ecu_opts *o)
{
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
		O_HELP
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
					      {0, 0, 0, 0}};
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
	hs_err err;
	double v;
	int c;
	int li = -1;
	while ((c = getopt_long(argc, argv, "l:i:s:T:p:q", longs, &li)) != -1) {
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
				fprintf(stderr, "hilsim-ecu: --axes '%s': a whole number 1..%u\n",
					optarg, HS_PROTO_MAX_AXES);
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
		case O_HELP: usage(stdout); return 1;
		default: return -1;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim-ecu: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	bool can = hs_can_link_iface(o->link) != NULL;
	if (can && (!o->dbc || !o->map)) {
		fprintf(stderr, "hilsim-ecu: --link %s needs --dbc FILE and --map FILE\n", o->link);
		return -1;
	}
	if (!can && (o->dbc || o->map)) {
		fprintf(stderr, "hilsim-ecu: --dbc and --map are for --link can:IFACE\n");
		return -1;
	}
	return 0;
}

/* HELLO at start: the encoder and the axes from hilsim's INFO, unless
 * given on the command line; a disagreement is said. */
static void take_info(ecu_opts *o, hs_ecu *ecu)
{
	hs_info info;
	hs_err err;
	if (hs_ecu_hello(ecu, &info, 1000, &err) != HS_OK) {
		fprintf(stderr,
			"hilsim-ecu: warning: %s; going on with --cpr %u, --counter-bits %u, %u "
			"%s\n",
			err.msg, o->ctl.cpr, o->ctl.counter_bits, o->ctl.axes,
			o->ctl.axes > 1 ? "axes" : "axis");
		return;
	}
	const hs_info_axis *a = &info.axis[0];
#define TAKE(given, field, from, name)                                                             \
	do {                                                                                       \
		if (!(given))                                                                      \
			field = from;                                                              \
		else if (field != (from))                                                          \
			fprintf(stderr,                                                            \
				"hilsim-ecu: warning: " name                                       \
				" %u given, hilsim says %u: using %u\n",                           \
				(unsigned)field, (unsigned)(from), (unsigned)field);               \
	} while (0)
	hs_ctl_cfg *cc = &o->ctl;
	TAKE(o->cpr_given, cc->cpr, a->cpr, "--cpr");
	TAKE(o->bits_given, cc->counter_bits, a->counter_bits, "--counter-bits");
	TAKE(o->axes_given, cc->axes, info.n_axes, "--axes");
	TAKE(o->bipolar_given, cc->bipolar, a->duty_mode == 1, "--bipolar");
#undef TAKE
	for (unsigned k = 1; k < info.n_axes; k++)
		if (info.axis[k].cpr != a->cpr && !o->cpr_given)
			fprintf(stderr,
				"hilsim-ecu: warning: axis %u has %u counts, axis 0 %u: all "
				"are read at %u\n",
				k, info.axis[k].cpr, a->cpr, o->ctl.cpr);
	if (!o->quiet)
		fprintf(stderr,
			"hilsim-ecu: session %08x: %u %s, dt %.0f us, %u counts, %u-bit "
			"counter, %s\n",
			info.session_id, o->ctl.axes, o->ctl.axes > 1 ? "axes" : "axis",
			(double)info.dt_ns / 1e3, o->ctl.cpr, o->ctl.counter_bits,
			o->ctl.bipolar ? "bipolar" : "unipolar");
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

/* The reply round trip by the ECU's own clock: a command's send time
 * against the first reply that echoes its seq (free-run replies repeat). */
#define RTT_SLOTS 64
#define RTT_BINS  20000
typedef struct rtt_log {
	uint32_t seq[RTT_SLOTS];
	int64_t sent_ns[RTT_SLOTS];
	hs_stats s;
	uint64_t bins[RTT_BINS];
} rtt_log;

static int64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Takes a reply's round trip into the statistics; gives it in ns, or -1
 * when the command it answers is not one this cycle sent and timed. */
static int64_t rtt_take(rtt_log *l, uint32_t echo)
{
	uint32_t k = echo % RTT_SLOTS;
	if (l->seq[k] != echo || echo == 0)
		return -1;
	l->seq[k] = 0;
	const int64_t rtt = mono_ns() - l->sent_ns[k];
	hs_stats_add(&l->s, rtt);
	return rtt;
}

/* Paced against a free-running plant, the two cycles keep the phase they
 * start with: a reply that comes near a whole period after its command
 * lands at this cycle's deadline, and then as often after it as before
 * (stale for a period: the loop's delay jumps). Once, after the first
 * ALIGN_SKIP cycles, the median of ALIGN_N round trips says where replies
 * land; when that is within a quarter period of the deadline's edge, the
 * next deadline moves by (median - period/2): replies then come mid-period.
 * Later drift is the plant's clock against this one (both CLOCK_MONOTONIC:
 * none). */
#define ALIGN_SKIP 10
#define ALIGN_N    31

typedef struct phase_align {
	int64_t rtt[ALIGN_N];
	int n;
	bool done;
} phase_align;

static int cmp_i64(const void *a, const void *b)
{
	const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
	return (x > y) - (x < y);
}

/* The shift in ns for the next deadline (0: none, or not yet). */
static int64_t phase_shift_ns(phase_align *pa, uint64_t cycle, int64_t rtt, int64_t period_ns)
{
	if (pa->done || cycle < ALIGN_SKIP || rtt < 0)
		return 0;
	pa->rtt[pa->n++] = rtt;
	if (pa->n < ALIGN_N)
		return 0;
	pa->done = true;
	qsort(pa->rtt, ALIGN_N, sizeof pa->rtt[0], cmp_i64);
	const int64_t med = pa->rtt[ALIGN_N / 2] % period_ns;
	if (med > period_ns / 4 && med < 3 * period_ns / 4)
		return 0;
	return med - period_ns / 2;
}

static void hex_line(FILE *f, const uint8_t *p, size_t n)
{
	for (size_t k = 0; k < n; k++)
		fprintf(f, "%02x", p[k]);
	fputc('\n', f);
}

/* The reference ECU on CAN, through the map's signals: every period, the
 * newest counts frame hilsim sent feeds the law, timed by its alive
 * counter (the frame comes every GenMsgCycleTime of plant time: counter
 * steps times that period, as firmware reading a periodic sensor frame
 * does), or, with no counter, by the kernel's receive stamp; and the command frame goes out, E2E
 * sealed. Frames that fail E2E are counted; after --e2e-limit of them the ECU goes to its safe
 * state (duty 0, latched), as firmware with E2E supervision does. */
static int run_can(const ecu_opts *o, law *ctl, const hs_profile *sp, FILE *log)
{
	hs_can_map map;
	hs_err err;
	if (hs_can_map_load(o->map, o->dbc, &map, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		return 2;
	}
	if (map.n_axes < o->ctl.axes) {
		fprintf(stderr, "hilsim-ecu: %s: duties for %u axes, --axes %u\n", o->map,
			map.n_axes, o->ctl.axes);
		hs_can_map_free(&map);
		return 2;
	}
	hs_can_bus *bus;
	if (hs_can_bus_open(hs_can_link_iface(o->link), map.fd, &bus, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		hs_can_map_free(&map);
		return 2;
	}
	int counts_frame = -1; /* the frame with axis 0's counts: a "reply" */
	for (int k = 0; k < map.n_tx && counts_frame < 0; k++)
		for (int f = 0; f < map.tx[k].n_fields; f++)
			if (map.tx[k].field[f].q == HS_CQ_COUNTS && map.tx[k].field[f].axis == 0)
				counts_frame = k;
	if (counts_frame < 0) {
		fprintf(stderr, "hilsim-ecu: %s: no frame carries axis 0's counts\n", o->map);
		hs_can_bus_close(bus);
		hs_can_map_free(&map);
		return 2;
	}
	hs_can_rx_state rx[HS_CAN_MAX_TX] = {0};
	hs_can_tx_state tx = {0};
	hs_reply r = {.n_axes = (uint8_t)o->ctl.axes};
	double duty[HS_PROTO_MAX_AXES] = {0};
	const uint64_t n_cycles = (uint64_t)llround(o->duration_s / o->period_s);
	uint64_t replies = 0, missed = 0, e2e_errors = 0, sent = 0, last_fresh = 0;
	bool safe = false;
	uint64_t sample_ns = 0; /* the counts frame's time: its alive counter x its period */
	int64_t last_rx_ns = 0;
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	uint64_t counts_every =
	    (uint64_t)fmax(1.0, (double)llround(map.tx[counts_frame].period_s / o->period_s));
	if (o->lockstep) { /* the first command goes out before any counts frame */
		hs_can_frame cmd;
		hs_can_ecu_command(&map, duty, &tx, &cmd);
		sent += hs_can_bus_send(bus, &cmd);
	}
	for (uint64_t k = 0; k <= n_cycles && !stop; k++) {
		double t = (double)k * o->period_s;
		next.tv_nsec += (long)llround(o->period_s * 1e9);
		while (next.tv_nsec >= 1000000000) {
			next.tv_nsec -= 1000000000;
			next.tv_sec++;
		}
		bool fresh = false;
		struct pollfd pfd = {.fd = hs_can_bus_fd(bus), .events = POLLIN};
		int64_t deadline = (int64_t)next.tv_sec * 1000000000 + next.tv_nsec, left;
		/* lockstep: no clock of its own. hilsim steps once per command and
		 * sends the counts frame after step j when (j + 1) is a multiple of
		 * its period in steps (and after the first): then wait for it, up
		 * to the timeout; after the others take only what has come */
		if (o->lockstep)
			deadline = mono_ns() + (k == 0 || (k + 1) % counts_every == 0
						    ? (int64_t)o->timeout_ms * 1000000
						    : 0);
		/* read what waits even when the deadline has passed (a late cycle
		 * still takes the newest frames), then wait for more until it */
		for (bool first = true; !stop && !(o->lockstep && fresh); first = false) {
			left = deadline - mono_ns();
			if (!first && left <= 0)
				break;
			if (left > 0) {
				struct timespec w = {left / 1000000000, left % 1000000000};
				if (ppoll(&pfd, 1, &w, NULL) <= 0)
					continue;
			}
			hs_can_frame f;
			while (hs_can_bus_recv(bus, &f) == 1) {
				hs_can_rx_state was = rx[counts_frame];
				if (hs_can_ecu_take(&map, &f, rx, &r) != counts_frame)
					continue;
				fresh = true;
				const hs_dbc_signal *al = map.tx[counts_frame].e2e.alive;
				int64_t rx_ns = f.t_ns ? f.t_ns : mono_ns();
				if (al && was.have_alive) {
					/* the frame is sampled every period of plant time: its
					 * counter gives the periods between two, exactly, up to
					 * its wrap (16 for 4 bits); the receive times say which
					 * wrap, so a long gap does not alias */
					double per_ns = map.tx[counts_frame].period_s * 1e9;
					uint64_t mod = al->length >= 63 ? 0 : 1ull << al->length;
					uint64_t d =
					    (rx[counts_frame].last_alive - was.last_alive) &
					    (mod ? mod - 1 : UINT64_MAX);
					if (mod && last_rx_ns &&
					    !o->lockstep) { /* wall time = plant time */
						double est = (double)(rx_ns - last_rx_ns) / per_ns;
						double wraps =
						    nearbyint((est - (double)d) / (double)mod);
						if (wraps > 0)
							d += (uint64_t)wraps * mod;
					}
					sample_ns += d * (uint64_t)llround(per_ns);
				} else if (!al) {
					sample_ns = (uint64_t)rx_ns;
				}
				last_rx_ns = rx_ns;
				r.sim_time_ns = sample_ns;
			}
		}
		if (fresh) {
			replies++;
			last_fresh = k;
			law_take(ctl, &r);
		} else {
			missed++;
		}
		e2e_errors = 0; /* frames dropped for a wrong CRC or a stuck counter */
		for (int i = 0; i < map.n_tx; i++)
			e2e_errors += rx[i].crc_errors + rx[i].repeated;
		if (!safe && e2e_errors >= o->e2e_limit) {
			safe = true;
			if (!o->quiet)
				fprintf(stderr,
					"hilsim-ecu: t = %.3f s: %" PRIu64
					" frames failed E2E: safe state, duty 0\n",
					t, e2e_errors);
		}
		if (!safe && replies &&
		    (double)(k - last_fresh) * o->period_s * 1e3 > o->rx_timeout_ms) {
			safe = true;
			if (!o->quiet)
				fprintf(stderr,
					"hilsim-ecu: t = %.3f s: no counts frame for %u ms: safe "
					"state, duty 0\n",
					t, o->rx_timeout_ms);
		}
		double sp_rpm = law_setpoint_rpm(ctl, sp, t);
		law_compute(ctl, sp_rpm * HS_TWO_PI / 60.0, k == n_cycles, duty);
		if (safe)
			for (unsigned a = 0; a < HS_PROTO_MAX_AXES; a++)
				duty[a] = 0.0;
		hs_can_frame cmd;
		hs_can_ecu_command(&map, duty, &tx, &cmd);
		sent += hs_can_bus_send(bus, &cmd);
		if (log) {
			double sim_t, speed, still;
			int64_t count;
			law_axis0(ctl, &sim_t, &speed, &count, &still, 0);
			fprintf(log, "%.6f,%.6f,%.3f,%.3f,%.6f,%" PRId64 ",%u\n", t, sim_t, sp_rpm,
				speed * 60.0 / HS_TWO_PI, duty[0], count, r.status);
		}
	}
	hs_can_bus_counts bc;
	hs_can_bus_counts_get(bus, &bc);
	uint64_t lost = 0;
	for (int i = 0; i < map.n_tx; i++)
		lost += rx[i].lost;
	if (!o->quiet)
		fprintf(stderr,
			"hilsim-ecu: can: %" PRIu64 " commands sent (%" PRIu64 " dropped), %" PRIu64
			" counts frames, %" PRIu64 " cycles without one; E2E: %" PRIu64
			" failed, %" PRIu64 " lost; %" PRIu64 " error frames%s\n",
			sent, bc.tx_dropped, replies, missed, e2e_errors, lost, bc.error_frames,
			safe ? "; ended in the safe state" : "");
	hs_can_bus_close(bus);
	hs_can_map_free(&map);
	return replies ? 0 : 1;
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

	if (hs_can_link_iface(o.link)) {
		law cl;
		o.ctl.period_s = o.period_s;
		FILE *clog = o.log ? fopen(o.log, "w") : NULL;
		if (o.log && !clog) {
			fprintf(stderr, "hilsim-ecu: cannot open %s for writing\n", o.log);
			hs_profile_free(&sp);
			return 2;
		}
		if (clog)
			fprintf(clog, "t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n");
		struct sigaction csa = {.sa_handler = on_signal};
		sigemptyset(&csa.sa_mask);
		sigaction(SIGINT, &csa, NULL);
		sigaction(SIGTERM, &csa, NULL);
		int crc = 2;
		if (law_init(&cl, &o.ctl, &sp, o.single, &err))
			fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		else
			crc = run_can(&o, &cl, &sp, clog);
		law_free(&cl);
		if (clog)
			fclose(clog);
		hs_profile_free(&sp);
		return crc;
	}
	hs_ecu *ecu;
	if (hs_ecu_open(o.link, &ecu, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		hs_profile_free(&sp);
		return 2;
	}
	if (!o.no_hello)
		take_info(&o, ecu);
	FILE *log = o.log ? fopen(o.log, "w") : NULL,
	     *rlog = o.reply_log ? fopen(o.reply_log, "w") : NULL;
	if ((o.log && !log) || (o.reply_log && !rlog)) {
		fprintf(stderr, "hilsim-ecu: cannot open %s for writing\n",
			!log && o.log ? o.log : o.reply_log);
		if (log)
			fclose(log);
		if (rlog)
			fclose(rlog);
		hs_ecu_close(ecu);
		hs_profile_free(&sp);
		return 2;
	}
	if (log)
		fprintf(log, "t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n");

	struct sigaction sa = {.sa_handler = on_signal};
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	if (o.priority) {
		struct sched_param p = {.sched_priority = o.priority};
		if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
			fprintf(stderr, "hilsim-ecu: SCHED_FIFO %d: %s (running SCHED_OTHER)\n",
				o.priority, strerror(errno));
		if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
			fprintf(stderr, "hilsim-ecu: mlockall: %s\n", strerror(errno));
	}

	law ctl;
	o.ctl.period_s = o.period_s;
	if (law_init(&ctl, &o.ctl, &sp, o.single, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		law_free(&ctl);
		return 2;
	}
	const uint64_t n_cycles = (uint64_t)llround(o.duration_s / o.period_s);
	double duty[HS_PROTO_MAX_AXES] = {0};
	uint64_t got_replies = 0, missed_replies = 0;
	static rtt_log rtt;
	hs_stats_init(&rtt.s, rtt.bins, RTT_BINS);
	uint8_t status = 0, status_seen = 0;
	hs_reply r;
	struct timespec next;
	clock_gettime(CLOCK_MONOTONIC, &next);
	phase_align pa = {.done = o.no_phase_align};
	const int64_t period_ns = (int64_t)llround(o.period_s * 1e9);

	for (uint64_t k = 0; k <= n_cycles && !stop; k++) {
		double t = (double)k * o.period_s;
		bool fresh = false;
		if (o.lockstep) {
			/* the command for this step went out last iteration (or now, k = 0) */
			if (k == 0)
				hs_ecu_send(ecu, duty, o.ctl.axes, 1, NULL);
			hs_status rs = hs_ecu_recv(ecu, &r, o.timeout_ms, &err);
			if (rs == HS_ERR_PROTO) {
				fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
				break;
			}
			fresh = rs == HS_OK;
			if (!fresh) {
				missed_replies++;
				if (got_replies == 0) {
					fprintf(stderr,
						"hilsim-ecu: no reply from %s within %d ms\n",
						o.link, o.timeout_ms);
					break;
				}
			}
		} else {
			next.tv_nsec += (long)period_ns;
			while (next.tv_nsec >= 1000000000) {
				next.tv_nsec -= 1000000000;
				next.tv_sec++;
			}
			/* until the deadline, take replies as they come (the newest
			 * counts; each is timed on arrival for the round trip) */
			int64_t last_rtt = -1;
			hs_reply tmp;
			struct pollfd pfd = {.fd = hs_ecu_fd(ecu), .events = POLLIN};
			int64_t deadline = (int64_t)next.tv_sec * 1000000000 + next.tv_nsec, left;
			while ((left = deadline - mono_ns()) > 0 && !stop) {
				struct timespec w = {left / 1000000000, left % 1000000000};
				if (ppoll(&pfd, 1, &w, NULL) <= 0)
					continue;
				while (hs_ecu_recv(ecu, &tmp, 0, &err) == HS_OK) {
					last_rtt = rtt_take(&rtt, tmp.echo_seq);
					r = tmp;
					fresh = true;
				}
			}
			if (!fresh)
				missed_replies++;
			const int64_t shift = phase_shift_ns(&pa, k, last_rtt, period_ns);
			if (shift) {
				int64_t at =
				    (int64_t)next.tv_sec * 1000000000 + next.tv_nsec + shift;
				next.tv_sec = (time_t)(at / 1000000000);
				next.tv_nsec = (long)(at % 1000000000);
				if (!o.quiet)
					fprintf(
					    stderr,
					    "hilsim-ecu: phase: replies came %.0f us after their "
					    "command (median of %d): the commands reach hilsim at "
					    "the edge of its cycle, where jitter moves a reply by "
					    "a "
					    "whole %.0f us period; this cycle moves %+.0f us so "
					    "that "
					    "they come mid-period\n",
					    (double)(shift + period_ns / 2) / 1e3, ALIGN_N,
					    (double)period_ns / 1e3, (double)shift / 1e3);
			}
		}
		if (fresh) {
			if (o.lockstep)
				rtt_take(&rtt, r.echo_seq);
			got_replies++;
			status = r.status;
			status_seen |= r.status;
			if (rlog) {
				size_t len;
				const uint8_t *raw = hs_ecu_last_frame(ecu, &len);
				hex_line(rlog, raw, len);
			}
			law_take(&ctl, &r);
		}
		double sp_rpm = law_setpoint_rpm(&ctl, &sp, t);
		double sp_rad_s = sp_rpm * HS_TWO_PI / 60.0;
		uint32_t latched = law_compute(&ctl, sp_rad_s, k == n_cycles, duty);
		double sim_t, speed, still;
		int64_t count;
		for (unsigned a = 0; a < o.ctl.axes && !o.quiet; a++)
			if (latched & (1u << a)) {
				law_axis0(&ctl, &sim_t, &speed, &count, &still, a);
				fprintf(
				    stderr,
				    "hilsim-ecu: t = %.3f s: axis %u: encoder stalled for %.0f ms: "
				    "fault latched, duty 0\n",
				    t, a, still * 1e3);
			}
		uint32_t seq;
		if (hs_ecu_send(ecu, duty, o.ctl.axes, o.lockstep ? (uint64_t)(k + 1) : 0, &seq) ==
		    HS_OK) {
			rtt.seq[seq % RTT_SLOTS] = seq;
			rtt.sent_ns[seq % RTT_SLOTS] = mono_ns();
		}
		if (log) {
			law_axis0(&ctl, &sim_t, &speed, &count, &still, 0);
			fprintf(log, "%.6f,%.6f,%.3f,%.3f,%.6f,%" PRId64 ",%u\n", t, sim_t, sp_rpm,
				speed * 60.0 / HS_TWO_PI, duty[0], count, status);
		}
	}
	if (o.lockstep) /* the answer to the final zero-duty command */
		hs_ecu_recv(ecu, &r, o.timeout_ms, &err);

	hs_ecu_counts ec;
	hs_ecu_counts_get(ecu, &ec);
	uint64_t bad = 0;
	for (int k = 0; k < HS_REJ_COUNT; k++)
		bad += ec.rejected[k];
	if (!o.quiet)
		fprintf(stderr,
			"hilsim-ecu: %" PRIu64 " commands sent, %" PRIu64 " replies, %" PRIu64
			" cycles without a fresh reply, %" PRIu64
			" bad frames dropped (crc %" PRIu64 "); status bits seen 0x%02x\n",
			ec.sent, ec.replies, missed_replies, bad, ec.rejected[HS_REJ_CRC],
			status_seen);
	(void)status;
	if (!o.quiet && rtt.s.n)
		fprintf(stderr,
			"hilsim-ecu: reply round trip (own clock, 1 us bins): n %" PRIu64
			" p50 %.0f p99 %.0f max %.1f us\n",
			rtt.s.n, (double)hs_stats_quantile_ns(&rtt.s, 0.5) / 1e3,
			(double)hs_stats_quantile_ns(&rtt.s, 0.99) / 1e3,
			(double)rtt.s.max_ns / 1e3);
	if (log)
		fclose(log);
	if (rlog)
		fclose(rlog);
	hs_ecu_close(ecu);
	law_free(&ctl);
	hs_profile_free(&sp);
	return got_replies ? 0 : 1;
}
