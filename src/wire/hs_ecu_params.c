/* The ECU parameter block (see hilsim/ecu_params.h). */
#include <string.h>

#include "hilsim/ecu_params.h"
#include "hilsim/proto.h"
#include "hs_bytes.h"

enum { OFF_GAINS = 8, OFF_DUR = 32, OFF_SCALE = 36, OFF_N = 40, OFF_PACE = 41, OFF_T = 44 };
#define OFF_RPM  (OFF_T + 4 * HS_ECU_PARAMS_MAX_POINTS)
#define OFF_RAMP (OFF_RPM + 4 * HS_ECU_PARAMS_MAX_POINTS)
#define OFF_CRC  (HS_ECU_PARAMS_SIZE - 4)

size_t hs_ecu_params_encode(const hs_ecu_params *p, uint8_t *buf, size_t cap)
{
	if (cap < HS_ECU_PARAMS_SIZE || p->n_points > HS_ECU_PARAMS_MAX_POINTS ||
	    p->time_scale < 1 || p->time_scale > HS_ECU_PARAMS_MAX_SCALE ||
	    p->pace > HS_ECU_PACE_LOCKSTEP)
		return 0;
	memset(buf, 0, HS_ECU_PARAMS_SIZE);
	put32(buf, HS_ECU_PARAMS_MAGIC);
	put16(buf + 4, HS_ECU_PARAMS_SIZE);
	put16(buf + 6, HS_ECU_PARAMS_VERSION);
	const float g[6] = {p->kp, p->ki, p->kd, p->lpf_hz, p->stall_ms, p->current_limit_A};
	for (int k = 0; k < 6; k++)
		putf32(buf + OFF_GAINS + 4 * k, g[k]);
	put32(buf + OFF_DUR, p->duration_ms);
	put32(buf + OFF_SCALE, p->time_scale);
	buf[OFF_N] = p->n_points;
	buf[OFF_PACE] = p->pace;
	for (unsigned k = 0; k < p->n_points; k++) {
		putf32(buf + OFF_T + 4 * k, p->t_s[k]);
		putf32(buf + OFF_RPM + 4 * k, p->rpm[k]);
		buf[OFF_RAMP + k] = p->ramp[k] ? 1 : 0;
	}
	put32(buf + OFF_CRC, hs_proto_crc32(buf, OFF_CRC));
	return HS_ECU_PARAMS_SIZE;
}

const char *hs_ecu_params_decode(const uint8_t *buf, size_t len, hs_ecu_params *out)
{
	if (len < HS_ECU_PARAMS_SIZE || get32(buf) != HS_ECU_PARAMS_MAGIC)
		return "no block";
	if (get16(buf + 4) != HS_ECU_PARAMS_SIZE || get16(buf + 6) != HS_ECU_PARAMS_VERSION)
		return "another size or version";
	if (get32(buf + OFF_CRC) != hs_proto_crc32(buf, OFF_CRC))
		return "bad CRC";
	hs_ecu_params p = {0};
	float *g[6] = {&p.kp, &p.ki, &p.kd, &p.lpf_hz, &p.stall_ms, &p.current_limit_A};
	for (int k = 0; k < 6; k++) {
		*g[k] = getf32(buf + OFF_GAINS + 4 * k);
		if (!finite_f32(*g[k]) || *g[k] < 0.0f)
			return "a gain or limit is negative or not finite";
	}
	if (!(p.lpf_hz > 0.0f))
		return "lpf_hz must be > 0";
	p.duration_ms = get32(buf + OFF_DUR);
	p.time_scale = get32(buf + OFF_SCALE);
	if (p.time_scale < 1 || p.time_scale > HS_ECU_PARAMS_MAX_SCALE)
		return "time_scale must be 1..64";
	p.pace = buf[OFF_PACE];
	if (p.pace > HS_ECU_PACE_LOCKSTEP)
		return "pace must be 0 (free) or 1 (lockstep)";
	p.n_points = buf[OFF_N];
	if (p.n_points > HS_ECU_PARAMS_MAX_POINTS)
		return "more than 32 setpoint points";
	for (unsigned k = 0; k < p.n_points; k++) {
		p.t_s[k] = getf32(buf + OFF_T + 4 * k);
		p.rpm[k] = getf32(buf + OFF_RPM + 4 * k);
		p.ramp[k] = buf[OFF_RAMP + k] != 0;
		if (!finite_f32(p.t_s[k]) || !finite_f32(p.rpm[k]) || p.t_s[k] < 0.0f ||
		    (k > 0 && !(p.t_s[k] > p.t_s[k - 1])))
			return "setpoint times must be finite, >= 0 and increasing";
	}
	*out = p;
	return NULL;
}
