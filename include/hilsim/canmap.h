/* The mapping between a DBC matrix and the bench: which signal is each
 * axis's duty, which frames hilsim sends and at what period, and which
 * plant quantity fills each of their signals. A small INI file:
 *
 *   [command]                 ; ECU -> hilsim
 *   frame = MotorCmd
 *   duty_0 = Duty0            ; one per axis: duty_K = SIGNAL
 *   alive = CmdAlive          ; optional E2E: the alive counter ...
 *   crc = CmdCrc              ; ... and the CRC-8 (both, or neither)
 *   data_id = 0x100           ; optional: the CRC's data id (default: the frame's id)
 *
 *   [frame MotorCounts]       ; hilsim -> ECU, one section per frame
 *   period_ms = 1             ; default: the DBC's GenMsgCycleTime
 *   Counts0 = counts          ; SIGNAL = QUANTITY[:AXIS]
 *   Alive = alive
 *   Crc = crc8
 *
 * Quantities: counts (wrapped to the signal's width), speed_rad_s,
 * speed_rpm, current_A, voltage_V, status (the reply's HS_ST_* bits),
 * alive, crc8, zero. Every signal of a sent frame must be mapped (zero
 * says so explicitly). Scaling is the DBC's; a value that does not fit
 * saturates and is counted.
 *
 * E2E, as AUTOSAR's profiles do it: the sender counts the alive signal up
 * by one (mod 2^length) per frame; the CRC is CRC-8/SAE-J1850 (poly 0x1D,
 * init 0xFF, final XOR 0xFF) over the data id's low and high byte, then
 * the frame's bytes with the CRC signal's bits as 0. The receiver drops a
 * frame whose CRC is wrong, or whose counter did not move (a repeat), and
 * counts a counter that jumped (frames lost) but takes that frame.
 *
 * Errors name the file, line, key and value. Init time only, except the
 * frame functions, which are RT-safe.
 */
#ifndef HILSIM_CANMAP_H
#define HILSIM_CANMAP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/dbc.h"
#include "hilsim/endpoint.h"
#include "hilsim/proto.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS_CAN_MAX_TX     8  /* frames hilsim sends */
#define HS_CAN_MAX_FIELDS 32 /* mapped signals in one frame */

typedef enum hs_can_qty {
	HS_CQ_COUNTS,
	HS_CQ_SPEED_RAD_S,
	HS_CQ_SPEED_RPM,
	HS_CQ_CURRENT_A,
	HS_CQ_VOLTAGE_V,
	HS_CQ_STATUS,
	HS_CQ_ALIVE,
	HS_CQ_CRC8,
	HS_CQ_ZERO,
	HS_CQ_COUNT
} hs_can_qty;

typedef struct hs_can_field {
	const hs_dbc_signal *sig; /* into the map's dbc */
	hs_can_qty q;
	unsigned axis;
} hs_can_field;

typedef struct hs_can_e2e {
	const hs_dbc_signal *alive, *crc; /* both NULL: no E2E */
	uint16_t data_id;
} hs_can_e2e;

typedef struct hs_can_tx {
	const hs_dbc_message *msg;
	double period_s;
	hs_can_field field[HS_CAN_MAX_FIELDS];
	int n_fields;
	hs_can_e2e e2e;
	int line;
} hs_can_tx;

typedef struct hs_can_map {
	char path[256];
	hs_dbc dbc;
	const hs_dbc_message *cmd;
	const hs_dbc_signal *duty[HS_PROTO_MAX_AXES];
	unsigned n_axes;
	hs_can_e2e cmd_e2e;
	hs_can_tx tx[HS_CAN_MAX_TX];
	int n_tx;
	bool fd;  /* a mapped frame is longer than 8 bytes: the bus must be CAN FD */
	bool brs; /* FD frames switch to the data bit rate ([bus] brs, default on) */
} hs_can_map;

/* Loads the DBC and the map; checks every name against the DBC. */
HS_API hs_status hs_can_map_load(const char *map_path, const char *dbc_path, hs_can_map *out,
				 hs_err *err);
HS_API void hs_can_map_free(hs_can_map *m);

HS_API const char *hs_can_qty_name(hs_can_qty q);

/* CRC-8/SAE-J1850 of n bytes, continuing from crc (start with 0xFF; the
 * caller XORs 0xFF at the end). */
HS_API uint8_t hs_crc8_j1850(uint8_t crc, const uint8_t *p, size_t n);
/* The E2E CRC of a frame's bytes (its CRC field taken as 0). */
HS_API uint8_t hs_can_e2e_crc(const hs_can_e2e *e, const uint8_t *data, unsigned dlc);

/* What a frame's signals carried, for the sender and the checker. */
typedef struct hs_can_tx_state {
	uint64_t alive;     /* the next alive value */
	uint64_t saturated; /* values that did not fit their signal */
} hs_can_tx_state;

/* Fills frame k from reply r: every mapped signal (speed, current and
 * voltage at float precision, as the wire protocol carries them), then the
 * alive counter and the CRC. A signal whose channel r lacks is 0. RT-safe. */
HS_API void hs_can_tx_fill(const hs_can_map *m, int k, const hs_hil_reply *r, hs_can_tx_state *st,
			   uint8_t *data);

/* E2E on receipt (the command, or a frame the ECU reads). */
typedef struct hs_can_rx_state {
	bool have_alive;
	uint64_t last_alive;
	uint64_t crc_errors, repeated, lost; /* dropped, dropped, taken with a gap */
} hs_can_rx_state;
/* True when the frame passes (or has no E2E). RT-safe. */
HS_API bool hs_can_e2e_check(const hs_can_e2e *e, const uint8_t *data, unsigned dlc,
			     hs_can_rx_state *st);
/* Fills the E2E fields of a frame to send (counter from st, then the CRC). */
HS_API void hs_can_e2e_seal(const hs_can_e2e *e, uint8_t *data, unsigned dlc, hs_can_tx_state *st);

/* Bus load of the map at a bitrate: frames per second and the percentage,
 * counting each frame's worst-case bits (classic: 47 + 8n + stuffing of
 * (34 + 8n - 1) / 4 for 11-bit ids, 67 + ... for 29-bit; FD frames at
 * the arbitration rate, an estimate). Commands at cmd_period_s. */
HS_API double hs_can_bus_load_pct(const hs_can_map *m, double cmd_period_s, double bitrate,
				  double *frames_per_s);
/* Worst-case bits on the wire of one classic frame of dlc bytes. */
HS_API unsigned hs_can_frame_bits(bool extended, unsigned dlc);

#ifdef __cplusplus
}
#endif
#endif
