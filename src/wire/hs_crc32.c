/* CRC-32, four bits at a time: 16 table entries instead of 256, so the
 * freestanding core stays small on a microcontroller. The host build
 * checks it against zlib's crc32() (tests/test_proto.c). */
#include "hilsim/crc32.h"

/* table[n] = CRC of the nibble n, reflected polynomial 0xEDB88320 */
static const uint32_t nibble_table[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t hs_crc32_sw(uint32_t crc, const uint8_t *p, size_t len)
{
	crc = ~crc;
	for (size_t k = 0; k < len; k++) {
		crc ^= p[k];
		crc = (crc >> 4) ^ nibble_table[crc & 15u];
		crc = (crc >> 4) ^ nibble_table[crc & 15u];
	}
	return ~crc;
}
