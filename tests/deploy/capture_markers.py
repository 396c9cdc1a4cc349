#!/usr/bin/env python3
"""Captures the UDP traffic on the loopback interface for a while and reports, per DDS domain
(RTPS port range 7400 + 250 * domain ... + 249, by destination port), the packets and bytes seen
and which of the given marker strings occurred in any payload: in all packets, and in the packets of
authenticated participants alone (DDS Security derives their GUID prefixes with the first bit set;
plain participants on the same domain announce themselves in the clear, as plain DDS does). A marker "cdr:NAME" matches NAME
serialised as a CDR string (length, bytes, NUL; either byte order), the form in which discovery
carries topic names, and not the same name in the permissions document that the authentication
handshake carries in plain text by design. Needs CAP_NET_RAW (AF_PACKET); exits 77 (skip) without
it.
  capture_markers.py SECONDS OUT.json DOMAIN[,DOMAIN...] MARKER...
Started before the traffic; writes OUT.json when SECONDS have passed."""
import json
import socket
import struct
import sys
import time

seconds, out, domains, markers = float(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
domains = [int(d) for d in domains.split(",")]
# Packets are told apart by destination port, so a domain's range must not overlap the kernel's
# ephemeral ports (participants' unicast sockets may use those, and would be counted wrongly).
with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
    low, high = (int(v) for v in f.read().split())
for d in domains:
    first, last = 7400 + 250 * d, 7400 + 250 * d + 249
    if first <= high and last >= low:
        print(f"capture_markers: domain {d}'s RTPS ports {first}-{last} overlap the ephemeral "
              f"ports {low}-{high}: choose a lower domain", file=sys.stderr)
        sys.exit(2)
try:
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
    sock.bind(("lo", 0))
except PermissionError:
    print("capture_markers: no permission for a raw socket (CAP_NET_RAW)", file=sys.stderr)
    sys.exit(77)
sock.settimeout(0.2)
report = {str(d): {"packets": 0, "bytes": 0, "markers": [], "authenticated_packets": 0,
                   "authenticated_bytes": 0, "authenticated_markers": []} for d in domains}
found = {str(d): set() for d in domains}
found_authenticated = {str(d): set() for d in domains}
def patterns(marker):
    if not marker.startswith("cdr:"):
        return [marker.encode()]
    name = marker[4:].encode() + b"\0"
    return [struct.pack("<I", len(name)) + name, struct.pack(">I", len(name)) + name]


encoded = [(m, patterns(m)) for m in markers]
end = time.monotonic() + seconds
while time.monotonic() < end:
    try:
        frame, address = sock.recvfrom(70000)
    except socket.timeout:
        continue
    if address[2] == socket.PACKET_OUTGOING:
        continue  # loopback shows every packet twice: once going out, once coming in
    ip = frame[14:]  # the loopback device's frames carry a 14-byte Ethernet header
    if len(ip) < 28 or ip[0] >> 4 != 4 or ip[9] != 17:
        continue
    header = (ip[0] & 0x0F) * 4
    dst_port = struct.unpack("!H", ip[header + 2:header + 4])[0]
    payload = ip[header + 8:]
    domain = (dst_port - 7400) // 250
    key = str(domain)
    if dst_port < 7400 or key not in report:
        continue
    report[key]["packets"] += 1
    report[key]["bytes"] += len(payload)
    # RTPS header: "RTPS", version (2), vendor (2), GUID prefix (12).
    authenticated = payload[:4] == b"RTPS" and len(payload) >= 20 and payload[8] & 0x80 != 0
    if authenticated:
        report[key]["authenticated_packets"] += 1
        report[key]["authenticated_bytes"] += len(payload)
    for name, needles in encoded:
        if any(n in payload for n in needles):
            found[key].add(name)
            if authenticated:
                found_authenticated[key].add(name)
for key in report:
    report[key]["markers"] = sorted(found[key])
    report[key]["authenticated_markers"] = sorted(found_authenticated[key])
with open(out, "w") as f:
    json.dump(report, f, indent=1)
