/* hilsim-fw: the reference ECU as firmware for an STM32F405 (Cortex-M4F).
 *
 *   start   clocks and pins, the console, the parameter block (setpoint
 *           profile, gains, duration; built-in defaults without one)
 *   session HELLO on the link UART every 100 periods until hilsim's INFO
 *           arrives; the encoder and the axes come from INFO
 *   loop    on each 1 ms SysTick (time-scaled: docs/pil.md): take the newest reply, run the shared
 *           control law (src/ctl, in float32), send the command. Command
 *           k is numbered k + 1 and stamped k ms: hilsim's trace maps
 *           firmware time to plant time with it.
 *   overrun a step still running when the next tick comes is an overrun:
 *           counted, and flagged in the next command (HS_CMD_ECU_OVERRUN)
 *           so hilsim counts it too; the ticks it swallowed are skipped
 *   lockstep (the parameter block's pace, docs/pil.md): no tick. HELLO
 *           once hilsim's first byte shows the link is there; then each
 *           step waits for the reply to the previous command, its time is
 *           the step count, and SysTick counts only the step's cost
 *           (profile.h), so under QEMU -icount the run is the same
 *           instructions every time, on a quiet or a loaded host
 *   end     after the duration: duty 0, BYE, a summary on the console
 *           (periods, overruns, stale replies, reply round trip p50/p99/max as this
 *           CPU's own clock measured it), then idle
 */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "console.h"
#include "hilsim/cobs.h"
#include "hilsim/ctl.h"
#include "hilsim/ecu_params.h"
#include "hilsim/proto.h"
#include "profile.h"
#include "stm32f4.h"
#include "tick.h"
#include "uart.h"

#define LINK_BAUD  921600u
#define RTT_BINS   1000u /* of 10 us times the time scale: 0..10 periods */
#define SENT_SLOTS 64u
/* a reply whose plant time lags this loop by more periods than the least
 * lag seen is stale: replies queued behind each other on a slow line */
#define STALE_PERIODS 5

extern volatile uint8_t hs_param_block[HS_ECU_PARAMS_SIZE]; /* the linker script places it */

static struct {
	hs_ecu_params prm;
	hs_ctlf ctl;
	uint8_t acc[HS_COBS_MAX(HS_PROTO_MAX_FRAME) + 1]; /* the frame being received */
	size_t acc_n;
	bool acc_overflow;
	bool have_info, have_reply;
	hs_info info;
	hs_reply reply; /* the newest */
	uint32_t sent_seq[SENT_SLOTS], sent_us[SENT_SLOTS];
	uint32_t rtt_hist[RTT_BINS + 1];
	uint32_t rtt_bin_us;
	uint32_t rtt_n, rtt_max_us;
	uint32_t replies, bad_frames, refused, overruns, ticks_missed, step_max_us;
	uint32_t rx_bytes; /* every byte the link brought */
	/* staleness: the reply's plant time against this loop's own period */
	bool running, have_lag;
	uint32_t k_now;
	int32_t lag_min;
	uint32_t stale;
} fw;

/* The demo's profile and hilsim-ecu's tuning, when no block was loaded. */
static void params_default(hs_ecu_params *p)
{
	*p = (hs_ecu_params){.kp = 4.9e-4f,
			     .ki = 0.168f,
			     .lpf_hz = 150.0f,
			     .duration_ms = 2500,
			     .time_scale = 1,
			     .n_points = 4,
			     .t_s = {0.0f, 0.1f, 0.9f, 1.7f},
			     .rpm = {0.0f, 3000.0f, 6000.0f, 1500.0f}};
}

static void send_frame(const uint8_t *frame, size_t len)
{
	uint8_t enc[HS_COBS_MAX(HS_PROTO_MAX_FRAME) + 1];
	size_t n = hs_cobs_encode(frame, len, enc, sizeof enc - 1);
	if (n == 0)
		return;
	enc[n++] = 0x00;
	uart_write(USART1_BASE, enc, n);
}

static void send_control(uint8_t type)
{
	uint8_t f[HS_PROTO_HEADER_SIZE + HS_PROTO_CRC_SIZE];
	/* lockstep: no clock but the step count */
	uint64_t t_ns = fw.prm.pace == HS_ECU_PACE_LOCKSTEP ? (uint64_t)fw.k_now * 1000000u
							    : (uint64_t)tick_us() * 1000u;
	hs_msg_header h = {.seq = 0, .time_ns = t_ns};
	send_frame(f, hs_proto_encode_control(&h, type, f, sizeof f));
}

static void rtt_take(uint32_t echo_seq, uint32_t now_us)
{
	uint32_t slot = echo_seq % SENT_SLOTS;
	if (fw.sent_seq[slot] != echo_seq || echo_seq == 0)
		return; /* a repeat (free-run replies every cycle), or too old */
	fw.sent_seq[slot] = 0;
	uint32_t rtt = now_us - fw.sent_us[slot];
	uint32_t bin = rtt / fw.rtt_bin_us;
	fw.rtt_hist[bin < RTT_BINS ? bin : RTT_BINS]++;
	fw.rtt_n++;
	if (rtt > fw.rtt_max_us)
		fw.rtt_max_us = rtt;
}

static void take_frame(const uint8_t *enc, size_t n)
{
	uint8_t f[HS_PROTO_MAX_FRAME];
	size_t len = hs_cobs_decode(enc, n, f, sizeof f);
	hs_msg_header h;
	if (len == 0 || hs_proto_check(f, len, &h) != HS_REJ_NONE) {
		fw.bad_frames++;
		return;
	}
	if (h.type == HS_MSG_REPLY) {
		hs_reply r;
		if (hs_proto_decode_reply(f, len, &r) != HS_REJ_NONE) {
			fw.bad_frames++;
			return;
		}
		if (fw.prm.pace != HS_ECU_PACE_LOCKSTEP) /* no clock in lockstep */
			rtt_take(r.echo_seq, tick_us());
		if (fw.running) { /* a backlog on the line shows as a growing lag */
			int32_t lag = (int32_t)(fw.k_now - (uint32_t)(r.sim_time_ns / 1000000u));
			if (!fw.have_lag || lag < fw.lag_min)
				fw.lag_min = lag;
			fw.have_lag = true;
			fw.stale += lag - fw.lag_min > STALE_PERIODS;
		}
		fw.reply = r;
		fw.have_reply = true;
		fw.replies++;
	} else if (h.type == HS_MSG_INFO) {
		fw.have_info = hs_proto_decode_info(f, len, &fw.info) == HS_REJ_NONE;
	} else if (h.type == HS_MSG_ERROR) {
		hs_error_msg e;
		if (hs_proto_decode_error(f, len, &e) == HS_REJ_NONE && fw.refused++ == 0) {
			con_str("hilsim-fw: hilsim refused a frame: error code ");
			con_u32(e.code);
			con_str("\n");
		}
	}
}

/* Every complete frame received so far; replies update fw.reply. */
static void poll_link(void)
{
	uint8_t b[128];
	size_t n;
	while ((n = uart_link_read(b, sizeof b)) > 0)
		for (size_t k = 0; k < n; k++) {
			fw.rx_bytes++;
			if (b[k] == 0x00) {
				if (fw.acc_n && !fw.acc_overflow)
					take_frame(fw.acc, fw.acc_n);
				else if (fw.acc_overflow)
					fw.bad_frames++;
				fw.acc_n = 0;
				fw.acc_overflow = false;
			} else if (fw.acc_n < sizeof fw.acc) {
				fw.acc[fw.acc_n++] = b[k];
			} else {
				fw.acc_overflow = true;
			}
		}
}

static void hello(void)
{
	uint32_t t = tick_count(), since = t;
	send_control(HS_MSG_HELLO);
	while (!fw.have_info) {
		t = tick_wait(t, poll_link);
		poll_link();
		if ((t - since) % 100u == 0)
			send_control(HS_MSG_HELLO);
		if ((t - since) % 1000u == 0) {
			con_str("hilsim-fw: no INFO from hilsim yet (");
			con_u32(t - since);
			con_str(" periods); HELLO again every 100 periods\n");
		}
	}
}

/* Lockstep: no clock to retry by (an emulator that counts instructions
 * jumps over idle time), so HELLO goes out once per burst of bytes from
 * hilsim: it pokes the link until the session starts. */
static void hello_lockstep(void)
{
	uint32_t seen = fw.rx_bytes;
	while (!fw.have_info) {
		uart_link_wait();
		poll_link();
		if (fw.rx_bytes != seen && !fw.have_info) {
			seen = fw.rx_bytes;
			send_control(HS_MSG_HELLO);
		}
	}
}

static void session_line(void)
{
	const hs_info *i = &fw.info;
	con_str("hilsim-fw: session ");
	con_hex(i->session_id);
	con_str(": ");
	con_u32(i->n_axes);
	con_str(" axis, dt ");
	con_u32((uint32_t)(i->dt_ns / 1000u));
	con_str(" us, ");
	con_u32(i->axis[0].cpr);
	con_str(" counts, ");
	con_u32(i->axis[0].counter_bits);
	con_str("-bit counter\n");
	if (i->dt_ns != 1000000u)
		con_str("hilsim-fw: warning: hilsim steps at another period than this "
			"firmware's 1 ms tick\n");
}

static bool control_init(void)
{
	const hs_ecu_params *p = &fw.prm;
	hs_ctlf_cfg c = {.kp = p->kp,
			 .ki = p->ki,
			 .kd = p->kd,
			 .lpf_hz = p->lpf_hz,
			 .period_s = 1e-3f,
			 .stall_ms = p->stall_ms,
			 .current_limit_A = p->current_limit_A,
			 .cpr = fw.info.axis[0].cpr,
			 .counter_bits = fw.info.axis[0].counter_bits,
			 .axes = fw.info.n_axes,
			 .bipolar = fw.info.axis[0].duty_mode == 1};
	const char *why = hs_ctlf_reset(&fw.ctl, &c);
	if (why) {
		con_str("hilsim-fw: control law: ");
		con_str(why);
		con_str("\n");
	}
	return !why;
}

/* One control step at period k: the newest reply in, the command out. */
static void step(uint32_t k, bool overran, size_t *cursor, uint8_t *f, size_t *len)
{
	if (fw.have_reply) {
		hs_ctlf_take_reply(&fw.ctl, &fw.reply);
		fw.have_reply = false;
	}
	float now_s = (float)k * 1e-3f;
	float sp_rpm = hs_ctlf_setpoint_at(fw.prm.t_s, fw.prm.rpm, fw.prm.ramp, fw.prm.n_points,
					   0.0f, cursor, now_s);
	hs_command cmd = {.h = {.seq = k + 1u, .time_ns = (uint64_t)k * 1000000u},
			  .n_axes = (uint8_t)fw.ctl.cfg.axes,
			  .flags = overran ? HS_CMD_ECU_OVERRUN : 0};
	hs_ctlf_compute(&fw.ctl, sp_rpm * (6.28318531f / 60.0f), k == fw.prm.duration_ms, cmd.duty);
	*len = hs_proto_encode_command(&cmd, f, HS_PROTO_MAX_FRAME);
}

/* The control loop: returns the periods run. */
static uint32_t run(void)
{
	const uint32_t n_cycles = fw.prm.duration_ms;
	size_t cursor = 0;
	bool overran = false;
	uint32_t t0 = tick_count(), last = t0;
	fw.running = true;
	for (uint32_t k = 0; k <= n_cycles;) {
		fw.k_now = k;
		uint32_t t = tick_wait(last, poll_link); /* replies taken as they come */
		if (t - last > 1u) { /* ticks swallowed by an overrun: skip them */
			fw.ticks_missed += t - last - 1u;
			k += t - last - 1u;
			if (k > n_cycles)
				k = n_cycles;
		}
		last = t;
		uint32_t start_us = tick_us();
		poll_link();
		uint8_t f[HS_PROTO_MAX_FRAME];
		size_t len;
		step(k, overran, &cursor, f, &len);
		uint32_t slot = (k + 1u) % SENT_SLOTS;
		fw.sent_seq[slot] = k + 1u;
		fw.sent_us[slot] = tick_us();
		send_frame(f, len);
		uint32_t step_us = tick_us() - start_us;
		if (step_us > fw.step_max_us)
			fw.step_max_us = step_us;
		overran = tick_count() != t; /* the next tick came before this step ended */
		fw.overruns += overran;
		k++;
	}
	return last - t0;
}

/* Lockstep: step k runs once the reply to command k (step k - 1's) is in. */
static uint32_t run_lockstep(void)
{
	size_t cursor = 0;
	fw.running = true;
	for (uint32_t k = 0; k <= fw.prm.duration_ms; k++) {
		fw.k_now = k;
		while (k > 0 && !(fw.have_reply && fw.reply.echo_seq == k)) {
			uart_link_wait();
			poll_link();
		}
		uint8_t f[HS_PROTO_MAX_FRAME];
		size_t len;
		prof_step_begin();
		step(k, false, &cursor, f, &len);
		prof_step_end();
		send_frame(f, len);
	}
	return fw.prm.duration_ms + 1u;
}

static uint32_t rtt_quantile_us(uint32_t permille)
{
	uint32_t want = (fw.rtt_n * permille + 999u) / 1000u, seen = 0;
	for (uint32_t b = 0; b <= RTT_BINS; b++)
		if ((seen += fw.rtt_hist[b]) >= want && want > 0)
			return b < RTT_BINS ? (b + 1u) * fw.rtt_bin_us : fw.rtt_max_us;
	return 0;
}

static void summary(uint32_t periods)
{
	con_str("hilsim-fw: done: ");
	con_u32(periods);
	con_str(" periods, ");
	con_u32(fw.overruns);
	con_str(" overruns, ");
	con_u32(fw.ticks_missed);
	con_str(" ticks missed, ");
	con_u32(fw.replies);
	con_str(" replies, ");
	con_u32(fw.bad_frames);
	con_str(" bad frames, ");
	con_u32(uart_link_lost());
	con_str(" bytes lost, ");
	con_u32(fw.stale);
	con_str(" stale replies; step max ");
	con_u32(fw.step_max_us);
	con_str(" us\n");
	if (fw.prm.pace == HS_ECU_PACE_LOCKSTEP)
		return; /* no clock: the step profile instead */
	con_str("hilsim-fw: reply round trip (this CPU's clock, ");
	con_u32(fw.rtt_bin_us);
	con_str(" us bins): n ");
	con_u32(fw.rtt_n);
	con_str(" (");
	con_u32(fw.rtt_hist[RTT_BINS]);
	con_str(" beyond 10 periods)");
	con_str(" p50 ");
	con_u32(rtt_quantile_us(500));
	con_str(" p99 ");
	con_u32(rtt_quantile_us(990));
	con_str(" max ");
	con_u32(fw.rtt_max_us);
	con_str(" us\n");
}

int main(void)
{
	bool clocks = board_init();
	con_init();
	con_str("\nhilsim-fw " HS_FW_VERSION ": STM32F405 (" HS_FW_TARGET_NAME
		"), 168 MHz, control law in float32\n");
#ifdef HS_FW_TEST_FAULT
	con_str("hilsim-fw: test build: jumping to an address with no code\n");
	((void (*)(void))0xFFFFFFF0u)();
#endif
	if (!clocks) {
		con_str("hilsim-fw: the HSE crystal or the PLL did not start: halted\n");
		return 1;
	}
	uint8_t block[HS_ECU_PARAMS_SIZE];
	for (size_t k = 0; k < sizeof block; k++)
		block[k] = hs_param_block[k];
	const char *why = hs_ecu_params_decode(block, sizeof block, &fw.prm);
	if (why) {
		con_str("hilsim-fw: parameter block: ");
		con_str(why);
		con_str(": built-in defaults\n");
		params_default(&fw.prm);
	} else {
		con_str("hilsim-fw: parameter block: ");
		con_u32(fw.prm.n_points);
		con_str(" setpoints, ");
		con_u32(fw.prm.duration_ms);
		if (fw.prm.pace == HS_ECU_PACE_LOCKSTEP) {
			con_str(" ms, lockstep\n");
		} else {
			con_str(" ms, time scale ");
			con_u32(fw.prm.time_scale);
			con_str("\n");
		}
	}
	bool lockstep = fw.prm.pace == HS_ECU_PACE_LOCKSTEP;
	uart_init(USART1_BASE, HS_FW_APB2_HZ, LINK_BAUD, (int)IRQ_USART1);
	if (!lockstep)
		tick_init(fw.prm.time_scale);
	fw.rtt_bin_us = 10u * fw.prm.time_scale;
	if (lockstep)
		hello_lockstep();
	else
		hello();
	session_line();
	if (!control_init())
		return 1;
	uint32_t periods = lockstep ? run_lockstep() : run();
	send_control(HS_MSG_BYE);
	summary(periods);
	if (lockstep)
		prof_report();
	con_str("hilsim-fw: end\n"); /* the last line: hilsim waits for it */
	return 0;
}
