/* Little-endian byte packing for the wire core's codecs (frames and the
 * ECU parameter block): explicit, so no struct padding or host byte order
 * leaks into a layout. Freestanding. Internal to src/wire. */
#ifndef HS_BYTES_H
#define HS_BYTES_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

/* An IEEE-754 single is finite unless its exponent bits are all ones
 * (inf, NaN); no <math.h> on a freestanding target. */
static inline bool finite_f32(float f)
{
	uint32_t v;
	memcpy(&v, &f, 4);
	return (v & 0x7F800000u) != 0x7F800000u;
}

static inline void put16(uint8_t *p, uint16_t v)
{
	p[0] = (uint8_t)v;
	p[1] = (uint8_t)(v >> 8);
}

static inline void put32(uint8_t *p, uint32_t v)
{
	for (int k = 0; k < 4; k++)
		p[k] = (uint8_t)(v >> (8 * k));
}

static inline void put64(uint8_t *p, uint64_t v)
{
	for (int k = 0; k < 8; k++)
		p[k] = (uint8_t)(v >> (8 * k));
}

static inline void putf32(uint8_t *p, float f)
{
	uint32_t v;
	memcpy(&v, &f, 4);
	put32(p, v);
}

static inline uint16_t get16(const uint8_t *p)
{
	return (uint16_t)(p[0] | (p[1] << 8));
}

static inline uint32_t get32(const uint8_t *p)
{
	return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
	       ((uint32_t)p[3] << 24);
}

static inline uint64_t get64(const uint8_t *p)
{
	return (uint64_t)get32(p) | ((uint64_t)get32(p + 4) << 32);
}

static inline float getf32(const uint8_t *p)
{
	uint32_t v = get32(p);
	float f;
	memcpy(&f, &v, 4);
	return f;
}

#endif
