/* The bare-loop baseline of launch_scripts/bench_node.sh: what this machine gives a loop
 * that does nothing but sleep to absolute deadlines on CLOCK_MONOTONIC
 * (clock_nanosleep TIMER_ABSTIME), optionally spinning the last SPIN_US microseconds, as
 * the node's control thread does. It stamps each wake-up with CLOCK_REALTIME, as the node
 * stamps its JointStates, so node and machine are compared like for like; a deadline
 * missed is counted and given up, never caught up, as in the node.
 *
 *   gcc -O2 -o bare_loop benches/bare_loop.c
 *   ./bare_loop RATE_HZ SECONDS [SPIN_US] [FIFO_PRIORITY]
 *
 * Prints each stamp period in nanoseconds, one a line, then "missed N".
 */
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static int64_t ns(clockid_t c) {
    struct timespec t;
    clock_gettime(c, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s RATE_HZ SECONDS [SPIN_US] [FIFO_PRIORITY]\n", argv[0]);
        return 2;
    }
    double rate = atof(argv[1]), seconds = atof(argv[2]);
    int64_t spin = argc > 3 ? (int64_t)(atof(argv[3]) * 1000) : 0;
    int prio = argc > 4 ? atoi(argv[4]) : 0;
    if (!(rate > 0) || !(seconds > 0)) {
        fprintf(stderr, "RATE_HZ and SECONDS must be positive\n");
        return 2;
    }
    if (prio > 0) {
        struct sched_param p = {.sched_priority = prio};
        int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
        if (rc) fprintf(stderr, "SCHED_FIFO %d refused: %s\n", prio, strerror(rc));
    }
    int64_t period = (int64_t)(1e9 / rate);
    long n = (long)(seconds * rate);
    int64_t *stamps = malloc(sizeof(int64_t) * (n + 1));
    long missed = 0;
    int64_t next = ns(CLOCK_MONOTONIC) + period;
    for (long k = 0; k <= n; k++) {
        int64_t wake = next - spin;
        struct timespec t = {wake / 1000000000LL, wake % 1000000000LL};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL) != 0) {
        }
        while (spin > 0 && ns(CLOCK_MONOTONIC) < next) {
        }
        stamps[k] = ns(CLOCK_REALTIME);
        int64_t now = ns(CLOCK_MONOTONIC);
        next += period;
        while (next <= now) {
            next += period;
            missed++;
        }
    }
    for (long k = 0; k < n; k++) printf("%lld\n", (long long)(stamps[k + 1] - stamps[k]));
    printf("missed %ld\n", missed);
    return 0;
}
