"""Shared by the drift probes (wakeup_drift.py, udp_drift.py): a probe run every PERIOD seconds
through a loaded phase and a rest, and the per-minute medians of what it measured, printed
against the first minute."""
import statistics
import sys
import time


def arguments(*defaults):
    """The script's positional arguments, each converted to its default's type; defaults for the
    missing ones. Exits with a message naming the argument that does not convert."""
    given = sys.argv[1:]
    values = []
    for i, default in enumerate(defaults):
        if i >= len(given):
            values.append(default)
            continue
        try:
            values.append(type(default)(given[i]))
        except ValueError:
            sys.exit(f"argument {i + 1}: expected {type(default).__name__}, got {given[i]!r} "
                     f"(see the script's docstring)")
    return tuple(values)


def probe_by_minute(start, end, probe, period_s=10.0):
    """Calls `probe` every period_s until `end` (time.monotonic()); its results by minute."""
    by_minute = {}
    while time.monotonic() < end:
        probe_start = time.monotonic()
        by_minute.setdefault(int((probe_start - start) // 60), []).append(probe())
        time.sleep(max(0.0, period_s - (time.monotonic() - probe_start)))
    return by_minute


def print_by_minute(by_minute, loaded_minutes, columns, phases=("load", "rest")):
    """columns: (heading, decimals, compare) for each value a probe returns; compare: the change
    against the first minute too. phases: the names of minutes before and after loaded_minutes."""
    print("minute  phase  " + "  |  ".join(c[0] for c in columns) + "  (medians of the probes)")
    first = None
    for minute in sorted(by_minute):
        rows = by_minute[minute]
        values = [statistics.median(r[i] for r in rows) for i in range(len(columns))]
        first = first or values
        cells = []
        for (_, decimals, compare), value, first_value in zip(columns, values, first):
            cell = f"{value:8.{decimals}f}"
            if compare:
                cell += f" ({value / first_value - 1:+6.1%})"
            cells.append(cell)
        phase = phases[0] if minute < loaded_minutes else phases[1]
        print(f"{minute + 1:6d}  {phase}  " + "  |  ".join(cells))
