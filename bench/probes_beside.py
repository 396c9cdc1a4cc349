#!/usr/bin/env python3
"""Do generic probes slow down beside lanecast's own load? No load of its own: run it beside a
soak (bench/README.md). Every 10 s for MINUTES: 2,000 loopback UDP ping-pongs between this
process and an echo process (round trip p50, p99), `perf bench sched pipe` (20,000 round trips
between two threads), 1,000 sleeps of 1 ms (late by, p99), and 20 units of fixed computation
(median wall time). Printed per minute: the medians of those probes. If they climb with the
soak's p99 and fall back at rest, the machine's state under that load is what drifts; if they
stay flat while the soak's p99 climbs, the drift is in lanecast's processes or in DDS.

  python3 bench/probes_beside.py [MINUTES=14]
"""
import multiprocessing
import socket
import statistics
import time

from drift_probes import arguments, print_by_minute, probe_by_minute
from machine_drift import unit
from udp_drift import bound_socket, echo, ping_round_trips_us
from wakeup_drift import pipe_us_per_round_trip, sleep_lateness_us


def compute_unit_ms(count=20):
    times = []
    for _ in range(count):
        t = time.perf_counter()
        unit()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def main():
    (minutes,) = arguments(14)
    print(f"== generic probes every 10 s for {minutes} min, no load of their own")
    echo_socket = bound_socket()
    echoer = multiprocessing.Process(target=echo, args=(echo_socket,))
    echoer.start()
    port = echo_socket.getsockname()[1]
    start = time.monotonic()
    by_minute = probe_by_minute(
        start, start + minutes * 60,
        lambda: (*ping_round_trips_us(port), pipe_us_per_round_trip(),
                 sleep_lateness_us(1000)[1], compute_unit_ms()))
    socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b"stop", echo_socket.getsockname())
    echoer.join()
    print_by_minute(by_minute, minutes, [("UDP ping-pong us: p50", 1, True), ("p99", 1, True),
                                         ("pipe round trip us", 2, True),
                                         ("1 ms sleep late by p99 us", 0, True),
                                         ("compute unit ms", 2, True)],
                    phases=("-", "-"))


if __name__ == "__main__":
    main()
