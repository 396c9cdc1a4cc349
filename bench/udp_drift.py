#!/usr/bin/env python3
"""Does loopback UDP slow down under a sustained loopback UDP load by itself? A sender process
writes RATE datagrams of 300 bytes a second (in a burst every millisecond) to a receiver process
that reads them all, for MINUTES, then REST minutes idle; no lanecast and no DDS. Throughout,
every 10 s: 2,000 ping-pongs of one datagram between two other processes, timed (round trip p50
and p99). Printed per minute: the medians of those probes, and the load's datagrams received.
If the round trip climbs through the loaded minutes as lanecastd's p99 does over a run
(bench/README.md) and falls back at rest, the loopback path is what drifts.

  python3 bench/udp_drift.py [MINUTES=10] [REST=3] [RATE=50000]
"""
import multiprocessing
import socket
import time

from drift_probes import arguments, print_by_minute, probe_by_minute


def sender(port, rate, stop_at):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    payload = bytes(300)
    per_ms = max(1, rate // 1000)
    next_at = time.monotonic()
    while time.monotonic() < stop_at:
        for _ in range(per_ms):
            s.sendto(payload, ("127.0.0.1", port))
        next_at += 0.001
        delay = next_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def receiver(sock, stop_at, counts):
    sock.settimeout(0.5)
    n = 0
    while time.monotonic() < stop_at:
        try:
            sock.recv(2048)
            n += 1
        except socket.timeout:
            pass
    counts.put(n)


def echo(sock):
    while True:
        data, peer = sock.recvfrom(64)
        if data == b"stop":
            return
        sock.sendto(data, peer)


def ping_round_trips_us(port, count=2000):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    rtts = []
    for i in range(count):
        t = time.perf_counter()
        s.sendto(i.to_bytes(4, "little"), ("127.0.0.1", port))
        try:
            s.recv(64)
        except socket.timeout:
            continue
        rtts.append((time.perf_counter() - t) * 1e6)
    rtts.sort()
    return rtts[len(rtts) // 2], rtts[int(len(rtts) * 0.99)]


def bound_socket():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    s.bind(("127.0.0.1", 0))
    return s


def main():
    minutes, rest, rate = arguments(10, 3, 50000)
    print(f"== loopback UDP drift: {rate} datagrams/s of 300 B for {minutes} min, then {rest} min "
          f"idle; 2,000 ping-pongs every 10 s")
    start = time.monotonic()
    stop_load = start + minutes * 60
    sink = bound_socket()
    echo_socket = bound_socket()
    counts = multiprocessing.Queue()
    procs = [
        multiprocessing.Process(target=receiver, args=(sink, stop_load, counts)),
        multiprocessing.Process(target=sender, args=(sink.getsockname()[1], rate, stop_load)),
    ]
    echoer = multiprocessing.Process(target=echo, args=(echo_socket,))
    for p in procs + [echoer]:
        p.start()
    echo_port = echo_socket.getsockname()[1]
    by_minute = probe_by_minute(start, stop_load + rest * 60,
                                lambda: ping_round_trips_us(echo_port))
    socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b"stop", echo_socket.getsockname())
    for p in procs + [echoer]:
        p.join()
    received = counts.get()
    print(f"the load: {received} datagrams received in {minutes} min "
          f"({received / (minutes * 60):.0f}/s of {rate}/s sent)")
    print_by_minute(by_minute, minutes, [("ping-pong round trip us: p50", 1, True),
                                         ("p99", 1, True)])


if __name__ == "__main__":
    main()
