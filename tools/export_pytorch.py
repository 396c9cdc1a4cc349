#!/usr/bin/env python3
"""Convert a PyTorch lane-change LSTM to a lanecast model file.

The PyTorch model is the paper's network: nn.LSTM(num_layers=2, batch_first=True) over windows of
(frames x features), then nn.Linear(units, 32) with ReLU, then nn.Linear(32, 1) with a sigmoid (or
nn.Linear(32, 3) with a softmax over keep/left/right). The layers are found by structure, whatever
the network names them: the one LSTM (the keys weight_ih_l0 ... of a state dict), then the two
Linear layers whose shapes chain after it. Where that is ambiguous, --layers names them. PyTorch's LSTM uses the gate order
(i, f, g, o), like lanecast, and two biases per layer (b_ih + b_hh), which are summed here.
The test vectors embedded in the file are computed by PyTorch itself (in float64), so every
lanecast load checks that lanecast computes what PyTorch computes.

Usage:
  export_pytorch.py --state-dict model.pt --features acc --out model.json
                    [--normalisation norm.json] [--name NAME] [--version V]
                    [--layers lstm=NAME,dense=NAME,out=NAME]
  export_pytorch.py --torchscript model.ts --features acc --out model.json ...
      (a torch.jit.save()d module: its parameters are read the same way)
  export_pytorch.py --fixture --out tests/data/pytorch_lstm.json
      (a seeded, randomly initialised model: how the committed test fixture is made)

PyTorch (Debian: python3-torch) is needed to run this tool, never to build or test lanecast.
"""
import argparse
import json
import sys

import torch
from torch import nn

PRESETS = {
    "cacc": (["LA", "LP", "PV", "RP", "RA", "RF", "FV", "LF"], ["dp", "dv", "da"]),
    "acc": (["LP", "PV", "RP"], ["dp", "dv"]),
    "following": (["LF", "FV", "RF"], ["dp", "dv", "da"]),
    "acc-alongside": (["LP", "PV", "RP", "LA", "RA"], ["dp", "dv", "da"]),
}


class LaneChangeLstm(nn.Module):
    def __init__(self, inputs, units=128, dense=32, classes=1):
        super().__init__()
        self.lstm = nn.LSTM(inputs, units, num_layers=2, batch_first=True)
        self.dense = nn.Linear(units, dense)
        self.out = nn.Linear(dense, classes)
        self.classes = classes

    def forward(self, x):
        y, _ = self.lstm(x)
        z = self.out(torch.relu(self.dense(y[:, -1])))
        return torch.sigmoid(z) if self.classes == 1 else torch.softmax(z, dim=1)


class ExportError(Exception):
    """The network is not one this tool can export; the message says what was expected."""


EXPECTED = ("expected the paper's network: one nn.LSTM (2 layers, tanh cells, batch_first, not "
            "bidirectional, no projections), then nn.Linear(units, d) with ReLU, then "
            "nn.Linear(d, 1) (sigmoid) or nn.Linear(d, 3) (softmax)")


def read_parameters(state_dict_path, torchscript_path):
    """The network's parameters by name, from a state dict or a TorchScript module."""
    if torchscript_path:
        try:
            module = torch.jit.load(torchscript_path, map_location="cpu")
        except (RuntimeError, ValueError) as e:
            raise ExportError(f"not a TorchScript module ({e})") from None
        return dict(module.state_dict())
    try:
        state = torch.load(state_dict_path, map_location="cpu")
    except Exception as e:  # a pickle of anything: torch raises many kinds
        raise ExportError(f"not a torch.save()d file ({type(e).__name__}: {e})") from None
    if isinstance(state, nn.Module):
        state = state.state_dict()
    if not isinstance(state, dict) or not all(torch.is_tensor(v) for v in state.values()):
        raise ExportError("expected a state_dict (parameter name -> tensor) or a whole nn.Module")
    return state


def parse_layers(text):
    if not text:
        return {}
    names = {}
    for item in text.split(","):
        role, _, name = item.partition("=")
        if role not in ("lstm", "dense", "out") or not name:
            raise SystemExit(f"--layers: expected lstm=NAME,dense=NAME,out=NAME, got '{item}'")
        names[role] = name
    return names


def prefix_of(name):
    return name.rpartition(".")[0] + "." if "." in name else ""


def find_lstm(state, named):
    prefixes = sorted({k[: -len("weight_ih_l0")] for k in state if k.endswith("weight_ih_l0")})
    if "lstm" in named:
        prefixes = [p for p in prefixes if p == named["lstm"] + "."]
        if not prefixes:
            raise ExportError(f"--layers: no LSTM named '{named['lstm']}' (its "
                              f"'{named['lstm']}.weight_ih_l0' is missing)")
    if len(prefixes) != 1:
        found = ", ".join(p.rstrip(".") or "(top level)" for p in prefixes) or "none"
        raise ExportError(f"{EXPECTED}; LSTM layers found: {found}"
                          + ("; name one with --layers lstm=NAME" if prefixes else ""))
    p = prefixes[0]
    if not p:
        raise ExportError(f"{EXPECTED}; the file holds an nn.LSTM alone")
    if any(k.startswith(p) and ("_reverse" in k or "weight_hr" in k) for k in state):
        raise ExportError(f"{EXPECTED}; '{p.rstrip('.')}' is bidirectional or has projections")
    layers = sorted({int(k[len(p) + len("weight_ih_l"):]) for k in state
                     if k.startswith(p + "weight_ih_l") and k[len(p) + 11:].isdigit()})
    if layers != [0, 1]:
        raise ExportError(f"{EXPECTED}; '{p.rstrip('.')}' has {len(layers)} layer(s)")
    for l in layers:
        for kind in ("weight_hh", "bias_ih", "bias_hh"):
            if f"{p}{kind}_l{l}" not in state:
                raise ExportError(f"{EXPECTED}; '{p}{kind}_l{l}' is missing")
    return p, state[p + "weight_hh_l0"].shape[1], state[p + "weight_ih_l0"].shape[1]


def find_linears(state, lstm_prefix, units, named):
    """The two Linear layers after the LSTM: (dense prefix, out prefix)."""
    linears = {prefix_of(k): v for k, v in state.items()
               if k.endswith("weight") and v.dim() == 2 and not k.startswith(lstm_prefix)
               and prefix_of(k) + "bias" in state}
    if "dense" in named or "out" in named:
        chosen = []
        for role in ("dense", "out"):
            p = named.get(role, "") + "."
            if p not in linears:
                raise ExportError(f"--layers: no Linear layer named '{named.get(role)}' "
                                  f"(Linear layers: {', '.join(q.rstrip('.') for q in linears)})")
            chosen.append(p)
        return tuple(chosen)
    chains = [(d, o) for d, wd in linears.items() for o, wo in linears.items()
              if d != o and wd.shape[1] == units and wo.shape[1] == wd.shape[0]
              and wo.shape[0] in (1, 3)]
    if len(chains) != 1:
        shapes = ", ".join(f"{q.rstrip('.')} {tuple(w.shape[::-1])}" for q, w in linears.items())
        raise ExportError(f"{EXPECTED}; Linear layers (in, out): {shapes or 'none'}; "
                          + ("several chain after the LSTM: name them with --layers "
                             "dense=NAME,out=NAME" if chains else
                             f"none chains after the LSTM's {units} units"))
    return chains[0]


def model_from_parameters(state, features, named):
    lstm, units, inputs = find_lstm(state, named)
    if inputs != features:
        raise ExportError(f"the LSTM takes {inputs} inputs per frame, the feature preset "
                          f"{features}: choose the preset it was trained on (--features)")
    dense, out = find_linears(state, lstm, units, named)
    classes = state[out + "weight"].shape[0]
    model = LaneChangeLstm(features, units, state[dense + "weight"].shape[0], classes)
    mapped = {}
    for k, v in state.items():
        for src, dst in ((lstm, "lstm."), (dense, "dense."), (out, "out.")):
            if k.startswith(src) and k[len(src):] in dict(getattr(model, dst[:-1]).named_parameters()):
                mapped[dst + k[len(src):]] = v
    try:
        model.load_state_dict(mapped)
    except RuntimeError as e:
        raise ExportError(f"{EXPECTED} ({e})") from None
    return model


def f32(x):
    """A float32 value as the shortest decimal that reads back to the same float32."""
    return float(f"{float(x):.9g}")


def matrix(t):
    return [[f32(v) for v in row] for row in t.detach().cpu().tolist()]


def vector(t):
    return [f32(v) for v in t.detach().cpu().tolist()]


def export(model, preset, frames, mean, std, name, version, inputs_raw, provenance):
    roles, quantities = PRESETS[preset]
    layers = []
    for l in range(model.lstm.num_layers):
        w_ih = getattr(model.lstm, f"weight_ih_l{l}")
        w_hh = getattr(model.lstm, f"weight_hh_l{l}")
        bias = getattr(model.lstm, f"bias_ih_l{l}") + getattr(model.lstm, f"bias_hh_l{l}")
        layers.append({"type": "lstm", "units": model.lstm.hidden_size, "gate_order": "ifgo",
                       "recurrent_activation": "sigmoid", "activation": "tanh",
                       "w_ih": matrix(w_ih), "w_hh": matrix(w_hh), "bias": vector(bias)})
    layers.append({"type": "dense", "activation": "relu", "w": matrix(model.dense.weight),
                   "bias": vector(model.dense.bias)})
    binary = model.classes == 1
    layers.append({"type": "dense", "activation": "sigmoid" if binary else "softmax",
                   "w": matrix(model.out.weight), "bias": vector(model.out.bias)})

    # Expected outputs from PyTorch in float64 on the float32 weights and inputs as written.
    reference = LaneChangeLstm(model.lstm.input_size, model.lstm.hidden_size,
                               model.dense.out_features, model.classes).double()
    with torch.no_grad():
        for (dst, src) in zip(reference.parameters(), model.parameters()):
            dst.copy_(torch.tensor([float(f"{v:.9g}") for v in src.detach().flatten().tolist()],
                                   dtype=torch.float64).reshape(src.shape))
        raw = torch.tensor(inputs_raw, dtype=torch.float64).reshape(len(inputs_raw), frames, -1)
        normalised = (raw - torch.tensor(mean, dtype=torch.float64)) / torch.tensor(std, dtype=torch.float64)
        expected = reference(normalised).tolist()

    return {
        "format": "lanecast-model", "format_version": 1, "name": name, "version": version,
        "features": {"preset": preset, "roles": roles, "quantities": quantities, "ego": [],
                     "frames": frames, "missing": "zeros", "window_end": "at_crossing",
                     "horizon_s": 0.0},
        "normalisation": {"mean": [f32(v) for v in mean], "std": [f32(v) for v in std]},
        "layers": layers,
        "decision": {"classes": ["keep", "change"] if binary else ["keep", "left", "right"],
                     "threshold": 0.5},
        "provenance": provenance,
        "metrics": {},
        "test_vectors": {"tolerance": 1e-5, "inputs": inputs_raw, "outputs": expected},
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--state-dict", help="a torch.save()d state_dict of the network")
    p.add_argument("--torchscript", help="a torch.jit.save()d module of the network")
    p.add_argument("--layers", help="lstm=NAME,dense=NAME,out=NAME: the layers' names in the "
                   "network, where finding them by structure is ambiguous")
    p.add_argument("--fixture", action="store_true", help="export a seeded random model (test fixture)")
    p.add_argument("--features", default="acc", choices=sorted(PRESETS))
    p.add_argument("--frames", type=int, default=5)
    p.add_argument("--units", type=int, default=128)
    p.add_argument("--classes", type=int, default=1, choices=[1, 3])
    p.add_argument("--normalisation", help="JSON {mean: [...], std: [...]} per feature of a frame")
    p.add_argument("--name", default="pytorch-export")
    p.add_argument("--version", default="1")
    p.add_argument("--vectors", type=int, default=12, help="number of test vectors")
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--out", required=True)
    a = p.parse_args()

    roles, quantities = PRESETS[a.features]
    features = len(roles) * len(quantities)
    torch.manual_seed(a.seed)
    if a.fixture:
        a.units = 16
        model = LaneChangeLstm(features, a.units, 32, a.classes)
    elif a.state_dict or a.torchscript:
        source = a.state_dict or a.torchscript
        try:
            state = read_parameters(a.state_dict, a.torchscript)
            model = model_from_parameters(state, features, parse_layers(a.layers))
        except ExportError as e:
            sys.exit(f"{source}: {e}")
        a.units = model.lstm.hidden_size
    else:
        p.error("give --state-dict, --torchscript or --fixture")
    model.eval()

    if a.normalisation:
        with open(a.normalisation) as f:
            norm = json.load(f)
        mean, std = norm["mean"], norm["std"]
    elif a.fixture:
        mean = [f32(v) for v in (torch.rand(features) * 30.0).tolist()]
        std = [f32(v) for v in (1.0 + torch.rand(features) * 10.0).tolist()]
    else:
        mean, std = [0.0] * features, [1.0] * features
    if len(mean) != features or len(std) != features:
        sys.exit(f"normalisation: expected {features} means and stds for preset {a.features}")

    gen = torch.Generator().manual_seed(a.seed + 1)
    inputs = [[f32(v) for v in row] for row in
              (torch.rand(a.vectors, a.frames * features, generator=gen) * 60.0).tolist()]
    provenance = {"exporter": "tools/export_pytorch.py", "torch": torch.__version__,
                  "source": "seeded random initialisation (fixture)" if a.fixture
                  else (a.state_dict or a.torchscript),
                  "seed": a.seed}
    doc = export(model, a.features, a.frames, mean, std, a.name, a.version, inputs, provenance)
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {a.out}: {a.features}, {a.units} units, {len(inputs)} test vectors from PyTorch {torch.__version__}")


if __name__ == "__main__":
    main()
