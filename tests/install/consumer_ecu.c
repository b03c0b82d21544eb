/* An ECU-side program built against an installed libhilsim-ecu: it
 * encodes the command of docs/protocol.md's example and compares it with
 * the bytes printed there, then talks to a UDP port nobody serves and
 * expects a clean timeout. Exit 0 when both hold. */
#include <stdio.h>
#include <string.h>

#include <hilsim/ecu.h>
#include <hilsim/proto.h>

int main(void)
{
	static const unsigned char want[] = {
	    0x48, 0x53, 0x01, 0x01, 0x01, 0x00, 0x00, 0x00, 0x40, 0x42, 0x0f, 0x00, 0x00, 0x00,
	    0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3f, 0x31, 0xd3, 0x83, 0xa8};
	hs_command c = {.h = {.seq = 1, .time_ns = 1000000}, .n_axes = 1, .duty = {0.5f}};
	uint8_t b[HS_PROTO_MAX_FRAME];
	size_t n = hs_proto_encode_command(&c, b, sizeof b);
	if (n != sizeof want || memcmp(b, want, n) != 0) {
		fprintf(stderr, "consumer: the encoded command differs from docs/protocol.md\n");
		return 1;
	}
	hs_ecu *ecu;
	hs_err err;
	if (hs_ecu_open("udp:127.0.0.1:9", &ecu, &err) != HS_OK) {
		fprintf(stderr, "consumer: %s\n", err.msg);
		return 1;
	}
	double duty = 0.25;
	hs_reply r;
	hs_status st = hs_ecu_send(ecu, &duty, 1, 0, NULL);
	if (st == HS_OK)
		st = hs_ecu_recv(ecu, &r, 20, &err);
	hs_ecu_close(ecu);
	if (st != HS_ERR_TIMEOUT && st != HS_ERR_IO) {
		fprintf(stderr, "consumer: expected no reply, got status %d\n", st);
		return 1;
	}
	printf("consumer_ecu: ok\n");
	return 0;
}
