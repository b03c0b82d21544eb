/* Serial transport: a raw tty, frames COBS-encoded and 0x00-delimited. */
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "hs_transport_impl.h"

/* Writes what is left of the pending frame; true when nothing is left. */
static bool flush_tail(hs_transport *t)
{
	while (t->tx_off < t->tx_len) {
		ssize_t w = write(t->fd, t->tx + t->tx_off, t->tx_len - t->tx_off);
		if (w <= 0)
			return false; /* full (EAGAIN) or gone: try again next time */
		t->tx_off += (size_t)w;
	}
	t->tx_len = t->tx_off = 0;
	return true;
}

static ssize_t serial_recv(hs_transport *t, uint8_t *buf, size_t cap, hs_peer *from, bool *bad)
{
	(void)from;
	if (t->tx_len)
		flush_tail(t);
	for (;;) {
		/* a complete frame already buffered? */
		uint8_t *z = memchr(t->rx, 0, t->rx_len);
		if (z) {
			size_t flen = (size_t)(z - t->rx);
			size_t n = 0;
			bool overflow = t->rx_overflow;
			if (flen > 0 && !overflow)
				n = hs_cobs_decode(t->rx, flen, buf, cap);
			memmove(t->rx, z + 1, t->rx_len - flen - 1);
			t->rx_len -= flen + 1;
			t->rx_overflow = false;
			if (flen == 0)
				return -2; /* back-to-back delimiters: an empty frame, counted */
			if (n == 0) {
				*bad = true;
				return 0;
			}
			return (ssize_t)n;
		}
		if (t->rx_len == sizeof t->rx) { /* no delimiter in a full buffer */
			t->rx_len = 0;
			t->rx_overflow = true;
		}
		ssize_t got = read(t->fd, t->rx + t->rx_len, sizeof t->rx - t->rx_len);
		if (got <= 0)
			return got == 0 || errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR
				   ? 0
				   : -1;
		t->rx_len += (size_t)got;
	}
}

/* A frame is sent whole or not at all: a short write keeps the tail, which
 * goes out first on the next send or receive. While a tail waits, a new
 * frame is refused (false: dropped and counted by the caller), never
 * interleaved. */
static bool serial_send(hs_transport *t, const uint8_t *buf, size_t len, const hs_peer *to)
{
	(void)to;
	if (!flush_tail(t))
		return false;
	size_t n = hs_cobs_encode(buf, len, t->tx, sizeof t->tx - 1);
	if (n == 0)
		return false;
	t->tx[n++] = 0;
	t->tx_len = n;
	t->tx_off = 0;
	flush_tail(t);
	return true;
}

static void serial_close(hs_transport *t)
{
	close(t->fd);
	free(t);
}

static const hs_transport_vt serial_vt = {serial_recv, serial_send, serial_close};

static speed_t baud_constant(unsigned baud)
{
	switch (baud) {
	case 9600: return B9600;
	case 19200: return B19200;
	case 38400: return B38400;
	case 57600: return B57600;
	case 115200: return B115200;
	case 230400: return B230400;
	case 460800: return B460800;
	case 921600: return B921600;
	case 1000000: return B1000000;
	case 2000000: return B2000000;
	case 4000000: return B4000000;
	default: return 0;
	}
}

hs_status hs_serial_wrap_fd(int fd, unsigned baud, bool raw, hs_transport **out, hs_err *err)
{
	*out = NULL;
	speed_t sp = baud_constant(baud);
	if (!sp)
		return hs_fail(
		    err, HS_ERR_INVALID,
		    "serial: baud %u: use 9600, 19200, 38400, 57600, 115200, 230400, 460800, "
		    "921600, 1000000, 2000000 or 4000000",
		    baud);
	if (raw) {
		struct termios tio;
		if (tcgetattr(fd, &tio) != 0)
			return hs_fail(err, HS_ERR_IO, "serial: not a tty: %s", strerror(errno));
		cfmakeraw(&tio);
		tio.c_cflag |= CLOCAL | CREAD;
		tio.c_cc[VMIN] = 0;
		tio.c_cc[VTIME] = 0;
		cfsetispeed(&tio, sp);
		cfsetospeed(&tio, sp);
		if (tcsetattr(fd, TCSANOW, &tio) != 0)
			return hs_fail(err, HS_ERR_IO, "serial: tcsetattr: %s", strerror(errno));
	}
	int fl = fcntl(fd, F_GETFL);
	if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) != 0)
		return hs_fail(err, HS_ERR_IO, "serial: O_NONBLOCK: %s", strerror(errno));
	hs_transport *t = calloc(1, sizeof *t);
	if (!t)
		return hs_fail(err, HS_ERR_NOMEM, "serial: out of memory");
	t->vt = &serial_vt;
	t->kind = HS_TRANSPORT_SERIAL;
	t->fd = fd;
	*out = t;
	return HS_OK;
}

hs_status hs_serial_open(const hs_link_spec *s, hs_transport **out, hs_err *err)
{
	int fd = open(s->path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
	if (fd < 0)
		return hs_fail(err, HS_ERR_IO, "serial: %s: %s", s->path, strerror(errno));
	hs_status st = hs_serial_wrap_fd(fd, s->baud, true, out, err);
	if (st) {
		hs_err e2;
		hs_fail(&e2, st, "%s: %s", s->path, err ? err->msg : "");
		if (err)
			*err = e2;
		close(fd);
	}
	return st;
}
