/* Lockstep PIL's HELLO poke (hs_pil_lockstep.h), and what hilsim reads of
 * the firmware's console (hilsim/pil.h): its end, its own account, its step
 * profile. */
#include "hs_pil_lockstep.h"

#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_clock.h"
#include "hilsim/pil.h"

#define POKE_EVERY_NS (50 * 1000 * 1000)
#define POKE_FOR_S    30.0

struct hs_pil_poker {
	pthread_t th;
	atomic_bool stop;
	char pty[64];
	char console[4096];
};

static bool session_started(const char *console)
{
	FILE *f = fopen(console, "r");
	if (!f)
		return false;
	char line[256];
	bool yes = false;
	while (!yes && fgets(line, sizeof line, f))
		yes = strstr(line, "hilsim-fw: session ") != NULL;
	fclose(f);
	return yes;
}

static void *poke_main(void *arg)
{
	hs_pil_poker *p = arg;
	int fd = open(p->pty, O_WRONLY | O_NOCTTY | O_NONBLOCK);
	double until = hs_mono_s() + POKE_FOR_S;
	const struct timespec nap = {0, POKE_EVERY_NS};
	while (fd >= 0 && !atomic_load(&p->stop) && hs_mono_s() < until &&
	       !session_started(p->console)) {
		const unsigned char delim = 0x00;
		(void)!write(fd, &delim, 1); /* a full pty buffer: the next one */
		nanosleep(&nap, NULL);
	}
	if (fd >= 0)
		close(fd);
	return NULL;
}

hs_pil_poker *hs_pil_poker_start(const char *pty, const char *console)
{
	hs_pil_poker *p = calloc(1, sizeof *p);
	if (!p)
		return NULL;
	snprintf(p->pty, sizeof p->pty, "%s", pty);
	snprintf(p->console, sizeof p->console, "%s", console);
	atomic_init(&p->stop, false);
	if (pthread_create(&p->th, NULL, poke_main, p) != 0) {
		free(p);
		return NULL;
	}
	return p;
}

void hs_pil_poker_stop(hs_pil_poker *p)
{
	if (!p)
		return;
	atomic_store(&p->stop, true);
	pthread_join(p->th, NULL);
	free(p);
}

bool hs_pil_wait_end(hs_pil *p, double timeout_s)
{
	double until = hs_mono_s() + timeout_s;
	const struct timespec nap = {0, 20 * 1000 * 1000};
	for (;;) {
		FILE *f = fopen(hs_pil_console(p), "r");
		char line[512];
		bool end = false;
		while (f && !end && fgets(line, sizeof line, f))
			end = strncmp(line, "hilsim-fw: end", 14) == 0;
		if (f)
			fclose(f);
		if (end)
			return true;
		if (!hs_pil_alive(p, NULL) || hs_mono_s() > until)
			return false;
		nanosleep(&nap, NULL);
	}
}

/* ---- the step profile ---- */

bool hs_pil_profile_read(const char *console, hs_pil_profile *out)
{
	FILE *f = fopen(console, "r");
	if (!f)
		return false;
	char line[512];
	bool found = false;
	hs_pil_profile p = {0};
	while (!found && fgets(line, sizeof line, f)) {
		const char *at = strstr(line, "hilsim-fw: step profile ");
		at = at ? strstr(at, "): n ") : NULL;
		found = at &&
			sscanf(at, "): n %lu mean %lu p99 %lu max %lu; stack %lu of %lu bytes used",
			       &p.n, &p.mean, &p.p99, &p.max, &p.stack_used, &p.stack_size) == 6;
	}
	fclose(f);
	if (found)
		*out = p;
	return found;
}

double hs_pil_cycles_to_insns(double cycles)
{
	/* SysTick counts virtual time at the core clock; -icount shift=N
	 * makes each instruction 2^N ns of it */
	return cycles / (HS_PIL_CLOCK_HZ * 1e-9 * (double)(1u << HS_PIL_ICOUNT_SHIFT));
}

void hs_pil_profile_text(const hs_pil_profile *p, char *buf, size_t cap)
{
	double mean = hs_pil_cycles_to_insns((double)p->mean),
	       p99 = hs_pil_cycles_to_insns((double)p->p99),
	       max = hs_pil_cycles_to_insns((double)p->max);
	double us = 1e6 / HS_PIL_CLOCK_HZ; /* per instruction at one a cycle */
	snprintf(buf, cap,
		 "control step over %lu steps: mean %.0f, p99 %.0f, max %.0f instructions "
		 "(QEMU -icount, not cycle-accurate): at %.0f MHz and one a cycle %.2f / %.2f / "
		 "%.2f us, max %.2f %% of the 1 ms period; stack %lu of %lu bytes used",
		 p->n, mean, p99, max, HS_PIL_CLOCK_HZ / 1e6, mean * us, p99 * us, max * us,
		 max * us / 1e3 * 100.0, p->stack_used, p->stack_size);
}

/* ---- the firmware's own account ---- */

/* From its console's summary line ("hilsim-fw: done: P periods, O overruns,
 * T ticks missed, R replies, B bad frames, L bytes lost, S stale replies;
 * ..."). In QEMU the firmware's clock is the host's: an overrun or a missed
 * tick of its microseconds-long step is the emulator running late, the
 * host's time, not the firmware's; so are stale replies beyond 1 % of its
 * periods (QEMU's UART, a host thread, late: quiet runs here have none or
 * one). */
bool hs_pil_console_slipped(const char *console, char *why, size_t cap)
{
	if (cap)
		why[0] = '\0';
	FILE *f = fopen(console, "r");
	if (!f)
		return false;
	char line[512];
	unsigned long per = 0, over = 0, missed = 0, stale = 0, p50 = 0, p99 = 0, max = 0;
	bool found = false, rtt = false;
	while (fgets(line, sizeof line, f)) {
		const char *d = strstr(line, "hilsim-fw: done: ");
		const char *t = strstr(line, "hilsim-fw: reply round trip");
		found |=
		    d && sscanf(d,
				"hilsim-fw: done: %lu periods, %lu overruns, %lu ticks missed, "
				"%*u replies, %*u bad frames, %*u bytes lost, %lu stale replies",
				&per, &over, &missed, &stale) == 4;
		t = t ? strstr(t, " p50 ") : NULL;
		rtt |= t && sscanf(t, " p50 %lu p99 %lu max %lu", &p50, &p99, &max) == 3;
	}
	fclose(f);
	if (!found)
		return false;
	int n =
	    snprintf(why, cap,
		     "the firmware counted %lu overruns and %lu ticks missed in %lu periods (%lu "
		     "stale replies)",
		     over, missed, per, stale);
	if (rtt && n > 0 && (size_t)n < cap)
		n += snprintf(why + n, cap - (size_t)n,
			      "; its reply round trip p50 %lu us, p99 %lu us, max %lu us", p50, p99,
			      max);
	hs_pil_profile prof;
	if (n > 0 && (size_t)n < cap && hs_pil_profile_read(console, &prof)) {
		char text[512];
		hs_pil_profile_text(&prof, text, sizeof text);
		snprintf(why + n, cap - (size_t)n, "; its %s", text);
	}
	return over > 0 || missed > 0 || stale * 100 > per;
}
