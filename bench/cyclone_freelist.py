# gdb script: how many freed samples Cyclone DDS 0.10 keeps for reuse in a running process, and
# their bytes. Cyclone puts every freed serialised sample of up to 256 bytes on a freelist of up to
# 8,192 (MAX_POOL_SIZE in ddsi_serdata_default.c) and never frees them: a backlog fills it. Needs
# the library's debug information (scripts/build-cyclonedds builds RelWithDebInfo). Attaching stops
# the process for ~0.7-1 s; bench/backlog_memory.sh uses that as its stall.
#   gdb -batch -ex "source bench/cyclone_freelist.py" -p PID
import gdb

gdb.execute("set pagination off")
# One domain per lanecast process: the root of the library's tree of domains.
root = int(gdb.parse_and_eval("dds_global.m_domains.root"))
node_offset = int(gdb.parse_and_eval("(long)&((struct dds_domain *)0)->m_node"))
domain = gdb.parse_and_eval(f"(struct dds_domain *){root - node_offset}")
freelist = domain["gv"]["serpool"]["freelist"]
sample = gdb.lookup_type("struct ddsi_serdata_default").pointer()
header = int(gdb.parse_and_eval("(long)&((struct ddsi_serdata_default *)0)->data"))
magazine = int(gdb.parse_and_eval("sizeof(((struct nn_freelistM *)0)->x)")) // 8

entries = 0
data_bytes = 0


def count(mag, n):
    global entries, data_bytes
    for i in range(n):
        entries += 1
        data_bytes += int(mag["x"][i].cast(sample)["size"])


# Each thread group's partly filled magazine, then the list of full ones.
for k in range(int(gdb.parse_and_eval("sizeof(((struct nn_freelist *)0)->inner)")) //
               int(gdb.parse_and_eval("sizeof(((struct nn_freelist *)0)->inner[0])"))):
    inner = freelist["inner"][k]
    if int(inner["m"]) != 0:
        count(inner["m"], int(inner["count"]))
full = freelist["mlist"]
while int(full) != 0:
    count(full, magazine)
    full = full["next"].cast(full.type)
# glibc adds 8-16 bytes to every block: counted as 16.
total = entries * (header + 16) + data_bytes
print(f"cyclone freelist: {entries} samples of {freelist['max']} at most, "
      f"{data_bytes} bytes of data, {header} of header each: {total / 1e6:.2f} MB")
