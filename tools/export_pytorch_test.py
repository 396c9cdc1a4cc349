#!/usr/bin/env python3
"""Checks tools/export_pytorch.py on networks as users write them: other layer names, nested
modules, TorchScript, and networks it must refuse with a plain message. Each exported file is then
loaded by lanecast, which verifies PyTorch's own test vectors (1e-5).

  python3 tools/export_pytorch_test.py BUILD_DIR DATA_DIR    (PyTorch: Debian's python3-torch)
"""
import json
import os
import subprocess
import sys
import tempfile

import torch
from torch import nn

TOOL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "export_pytorch.py")
FEATURES = 6  # the acc preset: 3 roles x (dp, dv)


class Renamed(nn.Module):  # fc / head instead of dense / out
    def __init__(self):
        super().__init__()
        self.encoder = nn.LSTM(FEATURES, 24, num_layers=2, batch_first=True)
        self.fc = nn.Linear(24, 16)
        self.head = nn.Linear(16, 1)

    def forward(self, x):
        y, _ = self.encoder(x)
        return torch.sigmoid(self.head(torch.relu(self.fc(y[:, -1]))))


class Nested(nn.Module):  # the linears inside an nn.Sequential, three classes
    def __init__(self):
        super().__init__()
        self.rnn = nn.LSTM(FEATURES, 20, num_layers=2, batch_first=True)
        self.classifier = nn.Sequential(nn.Linear(20, 8), nn.ReLU(), nn.Linear(8, 3))

    def forward(self, x):
        y, _ = self.rnn(x)
        return torch.softmax(self.classifier(y[:, -1]), dim=1)


class TwoHeads(Renamed):  # two Linear layers that could follow the LSTM: ambiguous
    def __init__(self):
        super().__init__()
        self.other = nn.Linear(24, 16)


class Bidirectional(nn.Module):
    def __init__(self):
        super().__init__()
        self.lstm = nn.LSTM(FEATURES, 16, num_layers=2, batch_first=True, bidirectional=True)
        self.dense = nn.Linear(32, 8)
        self.out = nn.Linear(8, 1)


def export(path, *extra):
    out = path + ".json"
    r = subprocess.run([sys.executable, TOOL, "--features", "acc", "--out", out, *extra],
                       capture_output=True, text=True)
    return r, out


def loads_in_lanecast(build, data, model):
    r = subprocess.run([os.path.join(build, "cli", "lanecast"), "evaluate", "--model", model,
                        "--data", data, "--recording", "1", "--alarms", "no"],
                       capture_output=True, text=True)
    return r.returncode == 0, (r.stdout + r.stderr).strip().splitlines()[-1:]


def main():
    build, data = sys.argv[1], sys.argv[2]
    failures = 0
    torch.manual_seed(7)
    with tempfile.TemporaryDirectory() as d:
        def check(label, ok, detail=""):
            nonlocal failures
            failures += 0 if ok else 1
            print(f"{'ok  ' if ok else 'FAIL'} {label}{': ' + detail if detail else ''}")

        for name, net in (("renamed", Renamed()), ("nested", Nested())):
            path = os.path.join(d, name + ".pt")
            torch.save(net.state_dict(), path)
            r, out = export(path, "--state-dict", path)
            check(f"{name}: exported", r.returncode == 0, r.stderr.strip())
            if r.returncode == 0:
                ok, last = loads_in_lanecast(build, data, out)
                check(f"{name}: lanecast loads it and verifies PyTorch's vectors", ok, " ".join(last))
                # The control: one bias changed, the vectors no longer hold and the load fails.
                with open(out) as f:
                    doc = json.load(f)
                doc["layers"][-1]["bias"][0] += 0.5
                with open(out, "w") as f:
                    json.dump(doc, f)
                ok, last = loads_in_lanecast(build, data, out)
                check(f"{name}, one bias changed: lanecast refuses it", not ok, " ".join(last))

        path = os.path.join(d, "scripted.ts")
        torch.jit.save(torch.jit.script(Renamed()), path)
        r, out = export(path, "--torchscript", path)
        check("TorchScript: exported", r.returncode == 0, r.stderr.strip())
        if r.returncode == 0:
            ok, last = loads_in_lanecast(build, data, out)
            check("TorchScript: lanecast loads it", ok, " ".join(last))

        path = os.path.join(d, "two_heads.pt")
        torch.save(TwoHeads().state_dict(), path)
        r, _ = export(path, "--state-dict", path)
        check("ambiguous: refused, asking for --layers",
              r.returncode != 0 and "--layers" in r.stderr and "Traceback" not in r.stderr,
              r.stderr.strip())
        r, out = export(path, "--state-dict", path, "--layers", "lstm=encoder,dense=fc,out=head")
        check("ambiguous with --layers: exported", r.returncode == 0, r.stderr.strip())

        path = os.path.join(d, "bidirectional.pt")
        torch.save(Bidirectional().state_dict(), path)
        r, _ = export(path, "--state-dict", path)
        check("bidirectional: refused plainly",
              r.returncode != 0 and "bidirectional" in r.stderr and "Traceback" not in r.stderr,
              r.stderr.strip())

        path = os.path.join(d, "renamed_cacc.pt")
        torch.save(Renamed().state_dict(), path)
        r = subprocess.run([sys.executable, TOOL, "--features", "cacc", "--state-dict", path,
                            "--out", path + ".json"], capture_output=True, text=True)
        check("wrong preset: refused, naming the inputs",
              r.returncode != 0 and "6 inputs" in r.stderr and "Traceback" not in r.stderr,
              r.stderr.strip())

        path = os.path.join(d, "garbage.pt")
        with open(path, "w") as f:
            f.write("not a torch file")
        r, _ = export(path, "--state-dict", path)
        check("not a torch file: refused plainly",
              r.returncode != 0 and "Traceback" not in r.stderr, r.stderr.strip())
    print("all passed" if failures == 0 else f"{failures} failed")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
