"""An encoder exported by ``mtlrp export``, read and run with numpy alone, as the file's
header ``mtlrp_forward`` describes (the same code as tests/fixtures/safetensors_forward.py)."""
import json
import struct

import numpy as np


def read_safetensors(path):
    blob = open(path, "rb").read()
    (n,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8 : 8 + n])
    meta = header.pop("__metadata__", {})
    tensors = {}
    for name, t in header.items():
        if t["dtype"] != "F32":
            raise ValueError(f"{path}: tensor {name}: expected F32, got {t['dtype']}")
        start, end = t["data_offsets"]
        data = np.frombuffer(blob[8 + n + start : 8 + n + end], dtype="<f4")
        tensors[name] = data.reshape(t["shape"]).astype(np.float64)
    return tensors, meta


class SafetensorsEncoder:
    def __init__(self, path):
        self.w, self.meta = read_safetensors(path)
        self.lrp = self.meta.get("mtlrp_method") == "lrp"
        self.n_inputs = self.w["normalization.mean"].size
        self.state_dim = (self.w["net.w"] if self.lrp else self.w["net.g"]).shape[-2]
        self.n_gates = 1 if self.lrp else self.w["net.gate.bias"].size

    def encode(self, rows):
        w = self.w
        x = (rows.astype(np.float64) - w["normalization.mean"]) / w["normalization.std"]
        if self.lrp:
            return x @ w["net.w"].T, np.ones((len(x), 1))
        logits = x @ w["net.gate.weight"].T + w["net.gate.bias"]
        chi = np.exp(logits - logits.max(axis=1, keepdims=True))
        chi /= chi.sum(axis=1, keepdims=True)
        f = x
        layers = sorted({int(k.split(".")[2]) for k in w if k.startswith("net.phi_pre.")})
        for i, k in enumerate(layers):
            if i > 0:
                f = np.maximum(f, 0.0)
            f = f @ w[f"net.phi_pre.{k}.weight"].T + w[f"net.phi_pre.{k}.bias"]
        projections = np.einsum("kmf,rf->rkm", w["net.g"], f)  # <G[k, i, :], f>
        return np.einsum("rk,rkm->rm", chi, projections), chi
