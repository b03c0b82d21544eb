/* Lockstep PIL's host side (private to the PIL part): the link poked
 * until the firmware's session starts. */
#ifndef HS_PIL_LOCKSTEP_H
#define HS_PIL_LOCKSTEP_H

typedef struct hs_pil_poker hs_pil_poker;

/* A thread that writes one frame delimiter (0x00, an empty frame) to the
 * firmware's link pty every 50 ms until its console says the session
 * started, for at most 30 s. A lockstep firmware has no clock to retry
 * its HELLO by, and QEMU drops what its pty gets before a peer opened it:
 * it says HELLO once per byte it gets. NULL if no thread could start. */
hs_pil_poker *hs_pil_poker_start(const char *pty, const char *console);
/* Stopped and joined; NULL is a no-op. */
void hs_pil_poker_stop(hs_pil_poker *p);

#endif
