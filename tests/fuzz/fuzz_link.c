/* libFuzzer target: the server side of the link on arbitrary traffic.
 * Byte 0 picks the transport and the allow-list; the rest is either a
 * serial byte stream (COBS reassembly, the frame-size limit) written into
 * a pipe, or datagrams (2-byte length, then the bytes) sent over UDP
 * loopback from 127.0.0.1. Every frame read is counted exactly once:
 * frames = valid commands + rejected (by reason), and a cycle's frame
 * budget is never exceeded.
 *   run: fuzz_link tests/fuzz/corpus-link */
#include <arpa/inet.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "hilsim/link.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void must(int cond)
{
	if (!cond)
		abort();
}

static void drain(hs_link *l)
{
	for (int cycle = 0; cycle < 10000; cycle++) {
		unsigned left = 8;
		hs_command c;
		hs_link_counts before, after;
		hs_link_counts_get(l, &before);
		bool any = false;
		while (left > 0 && hs_link_recv(l, &c, &left)) {
			must(c.n_axes >= 1 && c.n_axes <= 2);
			any = true;
		}
		hs_link_counts_get(l, &after);
		must(after.frames - before.frames <= 8);
		if (!any && left > 0)
			return; /* nothing waiting */
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size < 1 || size > 1 << 15)
		return 0;
	uint8_t mode = data[0];
	data++, size--;
	hs_link_cfg cfg = {.n_axes = 1 + (mode >> 7)};
	if (mode & 2) { /* an allow-list that admits no one, or only us */
		cfg.n_allow = 1;
		inet_pton(AF_INET, (mode & 4) ? "127.0.0.1" : "127.0.0.2", &cfg.allow_ipv4_be[0]);
	}
	hs_transport *t = NULL;
	hs_link *l = NULL;
	hs_err err;
	int wfd = -1, cfd = -1;
	unsigned port = 0;
	if (mode & 1) {
		hs_link_spec spec;
		if (hs_link_spec_parse("udp:127.0.0.1:0", true, &spec, &err) ||
		    hs_transport_open_server(&spec, &t, &err))
			return 0;
		port = hs_transport_local_port(t);
		cfd = socket(AF_INET, SOCK_DGRAM, 0);
	} else {
		int p[2];
		if (pipe(p) != 0)
			return 0;
		fcntl(p[1], F_SETFL, O_NONBLOCK);
		if (hs_transport_open_serial_fd(p[0], 115200, false, &t, &err)) {
			close(p[0]);
			close(p[1]);
			return 0;
		}
		wfd = p[1];
	}
	if (hs_link_new(t, &cfg, &l, &err)) {
		hs_transport_close(t);
		goto out;
	}
	if (wfd >= 0) {
		for (size_t off = 0; off < size;) {
			ssize_t w = write(wfd, data + off, size - off);
			if (w <= 0) {
				drain(l); /* the pipe is full: read, then write on */
				continue;
			}
			off += (size_t)w;
		}
		close(wfd);
		wfd = -1;
		drain(l);
	} else {
		struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
		inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
		for (size_t off = 0; off + 2 <= size;) {
			size_t n = (size_t)data[off] | ((size_t)data[off + 1] << 8);
			off += 2;
			if (n > size - off)
				n = size - off;
			sendto(cfd, data + off, n, 0, (struct sockaddr *)&a, sizeof a);
			off += n;
			drain(l);
		}
		usleep(100);
		drain(l);
	}
	hs_link_counts c;
	hs_link_counts_get(l, &c);
	must(c.frames == c.commands + c.rejected_total);
	if ((mode & 1) && cfg.n_allow && !(mode & 4))
		must(c.commands == 0); /* UDP: nobody is on the list (serial has no peers) */
	hs_link_free(l);
out:
	if (wfd >= 0)
		close(wfd);
	if (cfd >= 0)
		close(cfd);
	return 0;
}
