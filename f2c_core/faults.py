"""Injected sensor faults: what a broken sensor sends instead of its reading (for tests and benchmarks).

A fault is written as a short spec, the sensor node's ``fault`` parameter and the benchmarks' ``--fault``:

==================  =====================================================================================
spec                what the sensor sends
==================  =====================================================================================
``none``            its reading (no fault)
``stuck``           the first reading it took once faulty, for ever (a frozen driver)
``stuck:VALUE``     VALUE in every entry
``bias:B``          the reading + B in every entry (a miscalibrated offset)
``noise:STD``       the reading + Gaussian noise of std STD (seeded by the caller's generator)
``swap:I,J``        the reading with entries I and J exchanged (two wires crossed)
==================  =====================================================================================

Values stay float32 (pixel levels of an image view: rounded and clipped to 0..255).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

__all__ = ["FAULT_KINDS", "SensorFault", "parse_fault"]

FAULT_KINDS = ("none", "stuck", "bias", "noise", "swap")


@dataclass
class SensorFault:
    """One parsed fault (see the module docstring); :meth:`apply` turns a reading into what is sent."""

    kind: str = "none"
    value: float | None = None
    pair: tuple[int, int] | None = None
    _frozen: np.ndarray | None = None

    @property
    def active(self) -> bool:
        return self.kind != "none"

    def apply(self, values: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """What the faulty sensor sends for the reading ``values`` (a new array; ``values`` is not changed)."""
        x = np.array(values, dtype=np.float64, copy=True)
        flat = x.reshape(-1)
        if self.kind == "stuck":
            if self.value is not None:
                flat[:] = self.value
            else:
                if self._frozen is None:
                    self._frozen = x.copy()
                x = self._frozen.copy()
        elif self.kind == "bias":
            flat += self.value
        elif self.kind == "noise":
            rng = rng if rng is not None else np.random.default_rng()
            flat += rng.normal(0.0, self.value, size=flat.shape)
        elif self.kind == "swap":
            i, j = self.pair
            if max(i, j) >= flat.size:
                raise ValueError(f"fault swap:{i},{j} on a reading of {flat.size} values")
            flat[[i, j]] = flat[[j, i]]
        if np.asarray(values).dtype == np.uint8:
            return np.clip(np.rint(x), 0, 255).astype(np.uint8)
        return x.astype(np.float32)

    def reset(self) -> None:
        """Forget a ``stuck`` sensor's frozen reading (it freezes on the next one)."""
        self._frozen = None


def parse_fault(spec: str) -> SensorFault:
    """``'bias:0.5'`` -> :class:`SensorFault`; ValueError with the accepted forms for anything else."""
    text = (spec or "none").strip()
    forms = "none, stuck, stuck:VALUE, bias:B, noise:STD (> 0), swap:I,J (distinct indices >= 0)"
    m = re.fullmatch(r"(\w+)(?::(.+))?", text)
    if not m or m.group(1) not in FAULT_KINDS:
        raise ValueError(f"unknown sensor fault {spec!r}; accepted: {forms}")
    kind, arg = m.group(1), m.group(2)
    try:
        if kind == "none" and arg is None:
            return SensorFault()
        if kind == "stuck" and (arg is None or np.isfinite(float(arg))):
            return SensorFault("stuck", None if arg is None else float(arg))
        if kind == "bias" and arg is not None and np.isfinite(float(arg)):
            return SensorFault("bias", float(arg))
        if kind == "noise" and arg is not None and np.isfinite(float(arg)) and float(arg) > 0:
            return SensorFault("noise", float(arg))
        if kind == "swap" and arg is not None:
            i, j = (int(a) for a in arg.split(","))
            if i != j and min(i, j) >= 0:
                return SensorFault("swap", pair=(i, j))
    except ValueError:
        pass
    raise ValueError(f"bad sensor fault {spec!r}; accepted: {forms}")
