/* CAN databases (DBC files): the subset real motor-ECU matrices use, and
 * the packing of signals into frames.
 *
 *   BO_ 256 MotorCmd: 8 ECU                         a frame: id (bit 31 set:
 *    SG_ Duty : 0|16@1- (0.0001,0) [-1|1] "" HIL     29-bit), name, DLC, sender
 *    SG_ Alive : 48|4@1+ (1,0) [0|15] "" HIL        a signal: start|length@
 *   BA_ "GenMsgCycleTime" BO_ 256 1;                 1 Intel / 0 Motorola, + / -,
 *   VAL_ 256 Mode 0 "off" 1 "run" ;                  (factor,offset) [min|max] "unit"
 *   CM_ SG_ 256 Duty "PWM duty";
 *
 * Accepted: VERSION, NS_ (its keyword list), BS_, BU_, BO_, SG_, CM_ (any
 * object, multi-line text), VAL_, BA_DEF_ and BA_DEF_DEF_ (definitions),
 * BA_ "GenMsgCycleTime" on a frame. Refused, naming the file, the line and
 * the construct, never skipped: multiplexed signals (M, mN), other BA_
 * values, SIG_VALTYPE_ (float signals), VAL_TABLE_, SIG_GROUP_,
 * BO_TX_BU_, EV_, anything else. Signals up to 64 bits, frames up to 64
 * bytes (CAN FD). Init time only.
 *
 * Bit numbering is the DBC's: an Intel signal's start bit is its least
 * significant bit, counted from bit 0 of byte 0 upwards; a Motorola
 * signal's start bit is its most significant bit, and the bits below it
 * run down the byte, then on to bit 7 of the next byte.
 */
#ifndef HILSIM_DBC_H
#define HILSIM_DBC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS_CAN_MAX_DATA 64 /* bytes in a CAN FD frame */

typedef struct hs_dbc_value {
	int64_t raw;
	char *text;
} hs_dbc_value;

typedef struct hs_dbc_signal {
	char name[64];
	unsigned start_bit, length; /* length 1..64 */
	bool intel;                 /* @1: little endian; @0: Motorola, big endian */
	bool is_signed;             /* - : two's complement */
	double factor, offset;      /* physical = raw * factor + offset */
	double min, max;            /* physical range ([0|0]: the raw range) */
	char unit[32];
	char *comment;        /* CM_ SG_, or NULL */
	hs_dbc_value *values; /* VAL_ */
	size_t n_values;
	int line;
	unsigned float_bits; /* SIG_VALTYPE_: 32 (float32) or 64 (float64) IEEE 754; 0: integer */
	bool multiplexor;    /* M (or mNM): its value says which multiplexed signals are there */
	bool multiplexed;    /* mN: there only while the multiplexor reads mux_value */
	unsigned mux_value;
	bool fits; /* within its frame's bytes; one that is not is read with a warning,
		    * and a map may not use it (hs_dbc_get_raw and _set_raw touch only
		    * its bits within HS_CAN_MAX_DATA bytes) */
} hs_dbc_signal;

typedef struct hs_dbc_message {
	uint32_t id; /* without the extended flag */
	bool extended;
	char name[64];
	unsigned dlc; /* bytes, 0..64 */
	char sender[64];
	double cycle_ms; /* GenMsgCycleTime, 0 when not given */
	char *comment;
	hs_dbc_signal *signal;
	size_t n_signals;
	int line;
} hs_dbc_message;

/* What a BA_ value is set on; HS_DBC_DEFAULT is a BA_DEF_DEF_. */
typedef enum hs_dbc_attr_on {
	HS_DBC_ON_NETWORK,
	HS_DBC_ON_NODE,
	HS_DBC_ON_FRAME,
	HS_DBC_ON_SIGNAL,
	HS_DBC_ON_ENVVAR,
	HS_DBC_DEFAULT,
} hs_dbc_attr_on;

/* One BA_ (or BA_DEF_DEF_) as the file gives it. */
typedef struct hs_dbc_attr {
	char name[64];
	hs_dbc_attr_on on;
	uint32_t id; /* the frame's (ON_FRAME, ON_SIGNAL), without the flag */
	bool extended;
	char object[64]; /* the signal, node or variable name */
	bool is_string;
	double number; /* the value when a number */
	char *text;    /* the value as written (a string without its quotes) */
	int line;
} hs_dbc_attr;

typedef struct hs_dbc {
	char path[256];
	hs_dbc_message *msg;
	size_t n_msgs;
	char *warnings;    /* "file:line: text" lines: statements read and skipped (a
			    * comment or value description on a frame or signal the
			    * file does not have, a broken one); NULL when none */
	size_t n_warnings; /* how many lines warnings holds */
	hs_dbc_attr *attr; /* every BA_ and BA_DEF_DEF_, in file order */
	size_t n_attrs;
} hs_dbc;

/* Parses a DBC file (text: a string, name used in messages). Errors read
 * "motor.dbc:31: EV_: not supported (...)".
 * Also refused: two frames with one id or name. Overlapping signals, and
 * a signal that does not fit its frame (fits false), are read with a
 * warning. Names may start with a digit, BU_ may
 * span lines, strings may hold \" ; VAL_TABLE_ and BO_TX_BU_ are read and
 * change nothing, VECTOR__INDEPENDENT_SIG_MSG's signals are dropped (on
 * no frame). A CM_, VAL_ or BA_ that names a missing frame or signal, or
 * whose text is broken, is skipped with a line in out->warnings. A
 * refusal lists every error of the file: the first, then "; and N more:"
 * with the others while the message has room. */
HS_API hs_status hs_dbc_load_file(const char *path, hs_dbc *out, hs_err *err);
HS_API hs_status hs_dbc_load_string(const char *text, const char *name, hs_dbc *out, hs_err *err);
HS_API void hs_dbc_free(hs_dbc *d);

/* The attribute `name` set on signal s of frame m (s NULL: on frame m; m
 * NULL too: on the network), else its BA_DEF_DEF_ default, else NULL. */
HS_API const hs_dbc_attr *hs_dbc_attribute(const hs_dbc *d, const char *name,
					   const hs_dbc_message *m, const hs_dbc_signal *s);

/* Whether two signals of m share a bit: the first such pair (a before b
 * in the file) and their lowest shared bit. A file may hold them (read
 * with a warning); a frame hilsim sends may not (hs_can_map_load). */
HS_API bool hs_dbc_first_overlap(const hs_dbc_message *m, const hs_dbc_signal **a,
				 const hs_dbc_signal **b, unsigned *bit);

/* By name; NULL if none. */
HS_API const hs_dbc_message *hs_dbc_message_by_name(const hs_dbc *d, const char *name);
HS_API const hs_dbc_message *hs_dbc_message_by_id(const hs_dbc *d, uint32_t id, bool extended);
HS_API const hs_dbc_signal *hs_dbc_signal_by_name(const hs_dbc_message *m, const char *name);

/* ---- packing (RT-safe: no allocation, no system call) ---- */

/* The signal's raw bits out of data (data holds the frame's bytes; the
 * signal must lie within them), and in. */
HS_API uint64_t hs_dbc_get_raw(const uint8_t *data, const hs_dbc_signal *s);
HS_API void hs_dbc_set_raw(uint8_t *data, const hs_dbc_signal *s, uint64_t raw);

/* The raw value as an integer: sign-extended for a signed signal. */
HS_API int64_t hs_dbc_raw_to_int(const hs_dbc_signal *s, uint64_t raw);

/* Physical value of the signal in data. */
HS_API double hs_dbc_decode(const uint8_t *data, const hs_dbc_signal *s);
/* Writes physical value v: (v - offset) / factor, rounded to the nearest
 * raw value, saturated to [min, max] (when given) and to the raw range.
 * Returns false when it saturated (or v was NaN, written as the value
 * nearest 0 in range). */
HS_API bool hs_dbc_encode(uint8_t *data, const hs_dbc_signal *s, double v);
/* Writes an integer raw value wrapped to the signal's width (counters,
 * encoder counts). */
HS_API void hs_dbc_encode_wrapped(uint8_t *data, const hs_dbc_signal *s, int64_t raw);

#ifdef __cplusplus
}
#endif
#endif
