/* A micropush client in plain C: POSIX sockets, ZMTP 3.0 (NULL mechanism, REQ socket) and
 * msgpack written by hand, no library. It shows that nothing Python-specific is in the framing
 * (docs/rig.md, Contract 2); a rig whose loop is C or C++ would normally link libzmq and a
 * msgpack library instead (see docs/rig.md).
 *
 *   cc -O2 -o zmtp_client zmtp_client.c
 *   ./zmtp_client 127.0.0.1 5555 SEED < frames.txt
 *
 * stdin: one frame per line, "seq t robot_x robot_y cell_x cell_y" (s, px; no flow, both objects
 * seen). It resets the server with SEED, sends each frame as a step request with the episode's
 * token from the reset's reply, and prints one line
 * per reply: "seq u_x u_y freq done" (px/s, Hz), every number to 17 significant digits, or
 * "error <text>" for an error reply. Exit 0 when every reply came, 1 otherwise.
 */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static int fd = -1;

static int send_all(const void *buf, size_t n) {
    const char *p = buf;
    while (n > 0) {
        ssize_t k = send(fd, p, n, 0);
        if (k <= 0) return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

static int recv_all(void *buf, size_t n) {
    char *p = buf;
    while (n > 0) {
        ssize_t k = recv(fd, p, n, 0);
        if (k <= 0) return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

/* ---- ZMTP 3.0 framing ---- */

static int greet(void) {
    unsigned char g[64] = {0};
    g[0] = 0xFF;             /* signature: 0xFF, 8 bytes of padding, 0x7F */
    g[9] = 0x7F;
    g[10] = 3;               /* version 3.0 */
    g[11] = 0;
    memcpy(g + 12, "NULL", 4); /* mechanism, padded to 20 bytes; as-server 0; filler */
    if (send_all(g, 64) || recv_all(g, 64)) return -1;
    /* READY with the property Socket-Type = REQ */
    unsigned char ready[] = {0x04, 25, 5, 'R', 'E', 'A', 'D', 'Y', 11, 'S', 'o', 'c', 'k', 'e', 't', '-',
                             'T', 'y', 'p', 'e', 0, 0, 0, 3, 'R', 'E', 'Q'};
    if (send_all(ready, sizeof ready)) return -1;
    unsigned char head[2];
    if (recv_all(head, 2)) return -1; /* the server's READY: a short command frame */
    unsigned char body[256];
    return recv_all(body, head[1]);
}

static int send_frame(const unsigned char *data, size_t n, int more) {
    unsigned char head[9];
    size_t h;
    if (n < 256) {
        head[0] = more ? 0x01 : 0x00;
        head[1] = (unsigned char)n;
        h = 2;
    } else {
        head[0] = more ? 0x03 : 0x02;
        for (int i = 0; i < 8; i++) head[1 + i] = (unsigned char)((uint64_t)n >> (56 - 8 * i));
        h = 9;
    }
    return send_all(head, h) || send_all(data, n);
}

/* One message of a REQ socket: an empty delimiter frame, then the body. */
static int send_request(const unsigned char *data, size_t n) {
    return send_frame(NULL, 0, 1) || send_frame(data, n, 0);
}

/* The reply's body (after the empty delimiter); returns its length or -1. */
static long recv_reply(unsigned char *buf, size_t cap) {
    for (;;) {
        unsigned char flags;
        uint64_t n = 0;
        if (recv_all(&flags, 1)) return -1;
        if (flags & 0x02) {
            unsigned char s[8];
            if (recv_all(s, 8)) return -1;
            for (int i = 0; i < 8; i++) n = (n << 8) | s[i];
        } else {
            unsigned char s;
            if (recv_all(&s, 1)) return -1;
            n = s;
        }
        if (n > cap) return -1;
        if (recv_all(buf, n)) return -1;
        if (flags & 0x04) continue;   /* a command (PING): not a message */
        if (!(flags & 0x01)) return (long)n; /* the last frame: the body */
    }
}

/* ---- msgpack, by hand ---- */

static unsigned char out[512];
static size_t len;

static void put(unsigned char b) { out[len++] = b; }
static void put_map(int n) { put((unsigned char)(0x80 | n)); }
static void put_array(int n) { put((unsigned char)(0x90 | n)); }
static void put_str(const char *s) {
    size_t n = strlen(s);
    put((unsigned char)(0xa0 | n));
    memcpy(out + len, s, n);
    len += n;
}
static void put_uint(uint64_t v) {
    if (v < 128) { put((unsigned char)v); return; }
    put(0xcf);
    for (int i = 0; i < 8; i++) put((unsigned char)(v >> (56 - 8 * i)));
}
static void put_double(double d) {
    uint64_t u;
    memcpy(&u, &d, 8);
    put(0xcb);
    for (int i = 0; i < 8; i++) put((unsigned char)(u >> (56 - 8 * i)));
}
static void put_bool(int b) { put(b ? 0xc3 : 0xc2); }

/* A minimal reader: enough to walk a reply and pick the fields printed. */
typedef struct { const unsigned char *p, *end; } reader;

static uint64_t be(const unsigned char *p, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; i++) v = (v << 8) | p[i];
    return v;
}

static int skip(reader *r);

static int read_str(reader *r, const unsigned char **s, size_t *n) {
    unsigned char b = *r->p++;
    if ((b & 0xe0) == 0xa0) *n = b & 0x1f;
    else if (b == 0xd9) *n = *r->p++;
    else if (b == 0xda) { *n = (size_t)be(r->p, 2); r->p += 2; }
    else return -1;
    *s = r->p;
    r->p += *n;
    return 0;
}

static int read_number(reader *r, double *d) {
    unsigned char b = *r->p++;
    if (b <= 0x7f) { *d = b; return 0; }
    if (b >= 0xe0) { *d = (signed char)b; return 0; }
    if (b == 0xcb) { uint64_t u = be(r->p, 8); memcpy(d, &u, 8); r->p += 8; return 0; }
    if (b == 0xca) { uint32_t u = (uint32_t)be(r->p, 4); float f; memcpy(&f, &u, 4); *d = f; r->p += 4; return 0; }
    if (b >= 0xcc && b <= 0xcf) { int n = 1 << (b - 0xcc); *d = (double)be(r->p, n); r->p += n; return 0; }
    if (b >= 0xd0 && b <= 0xd3) {
        int n = 1 << (b - 0xd0);
        int64_t v = (int64_t)be(r->p, n);
        if (n < 8 && (v >> (8 * n - 1))) v -= (int64_t)1 << (8 * n);
        *d = (double)v;
        r->p += n;
        return 0;
    }
    return -1;
}

static int skip(reader *r) {
    unsigned char b = *r->p;
    size_t n;
    const unsigned char *s;
    if ((b & 0xe0) == 0xa0 || b == 0xd9 || b == 0xda) return read_str(r, &s, &n);
    if ((b & 0xf0) == 0x90 || b == 0xdc) {
        r->p++;
        if (b == 0xdc) { n = (size_t)be(r->p, 2); r->p += 2; } else n = b & 0x0f;
        for (size_t i = 0; i < n; i++) if (skip(r)) return -1;
        return 0;
    }
    if ((b & 0xf0) == 0x80 || b == 0xde) {
        r->p++;
        if (b == 0xde) { n = (size_t)be(r->p, 2); r->p += 2; } else n = b & 0x0f;
        for (size_t i = 0; i < 2 * n; i++) if (skip(r)) return -1;
        return 0;
    }
    if (b == 0xc0 || b == 0xc2 || b == 0xc3) { r->p++; return 0; }
    double d;
    return read_number(r, &d);
}

static int print_reply(const unsigned char *buf, long n) {
    reader r = {buf, buf + n};
    unsigned char b = *r.p++;
    size_t pairs = (b & 0xf0) == 0x80 ? (size_t)(b & 0x0f) : (b == 0xde ? (size_t)be(r.p, 2) : 0);
    if (b == 0xde) r.p += 2;
    double seq = -1, ux = 0, uy = 0, freq = 0;
    int done = 0;
    for (size_t i = 0; i < pairs; i++) {
        const unsigned char *k;
        size_t kn;
        if (read_str(&r, &k, &kn)) return -1;
        if (kn == 5 && !memcmp(k, "error", 5)) {
            const unsigned char *s;
            size_t sn;
            if (read_str(&r, &s, &sn)) return -1;
            printf("error %.*s\n", (int)sn, s);
            return 0;
        } else if (kn == 3 && !memcmp(k, "seq", 3)) {
            if (read_number(&r, &seq)) return -1;
        } else if (kn == 1 && k[0] == 'u') {
            r.p++; /* a fixarray of 2 */
            if (read_number(&r, &ux) || read_number(&r, &uy)) return -1;
        } else if (kn == 4 && !memcmp(k, "freq", 4)) {
            if (read_number(&r, &freq)) return -1;
        } else if (kn == 4 && !memcmp(k, "done", 4)) {
            done = *r.p++ == 0xc3;
        } else if (skip(&r)) {
            return -1;
        }
    }
    printf("%.0f %.17g %.17g %.17g %d\n", seq, ux, uy, freq, done);
    return 0;
}

/* The reset reply's "token" (a string the episode's owner sends with every step), or -1. */
static int read_token(const unsigned char *buf, long n, char *tok, size_t cap) {
    reader r = {buf, buf + n};
    unsigned char b = *r.p++;
    size_t pairs = (b & 0xf0) == 0x80 ? (size_t)(b & 0x0f) : (b == 0xde ? (size_t)be(r.p, 2) : 0);
    if (b == 0xde) r.p += 2;
    for (size_t i = 0; i < pairs; i++) {
        const unsigned char *k, *s;
        size_t kn, sn;
        if (read_str(&r, &k, &kn)) return -1;
        if (kn == 5 && !memcmp(k, "token", 5)) {
            if (read_str(&r, &s, &sn) || sn >= cap) return -1;
            memcpy(tok, s, sn);
            tok[sn] = 0;
            return 0;
        }
        if (skip(&r)) return -1;
    }
    return -1;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: %s HOST PORT SEED < frames.txt\n", argv[0]);
        return 2;
    }
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)atoi(argv[2]));
    if (inet_pton(AF_INET, argv[1], &a.sin_addr) != 1) return 2;
    fd = socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) || greet()) {
        fprintf(stderr, "no ZMTP server at %s:%s\n", argv[1], argv[2]);
        return 1;
    }
    static unsigned char buf[1 << 20];
    len = 0;
    put_map(3);
    put_str("v"); put_uint(2);
    put_str("type"); put_str("reset");
    put_str("seed"); put_uint((uint64_t)atoll(argv[3]));
    long got;
    char token[65];
    if (send_request(out, len) || (got = recv_reply(buf, sizeof buf)) < 0 || read_token(buf, got, token, sizeof token)) {
        fprintf(stderr, "the server did not start the episode\n");
        return 1;
    }
    unsigned long seq;
    double t, rx, ry, cx, cy;
    while (scanf("%lu %lf %lf %lf %lf %lf", &seq, &t, &rx, &ry, &cx, &cy) == 6) {
        len = 0;
        put_map(9);
        put_str("v"); put_uint(2);
        put_str("type"); put_str("step");
        put_str("token"); put_str(token);
        put_str("seq"); put_uint(seq);
        put_str("t"); put_double(t);
        put_str("robot"); put_array(2); put_double(rx); put_double(ry);
        put_str("cell"); put_array(2); put_double(cx); put_double(cy);
        put_str("robot_ok"); put_bool(1);
        put_str("cell_ok"); put_bool(1);
        long n;
        if (send_request(out, len) || (n = recv_reply(buf, sizeof buf)) < 0 || print_reply(buf, n)) return 1;
    }
    close(fd);
    return 0;
}
