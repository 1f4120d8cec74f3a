"""Perturbations of held-out sequences for ``mimetic eval symbols --perturb NOISE[,WARP]``.

:class:`Perturbation` (Gaussian joint noise [rad] and a random smooth monotone time warp),
its parser :func:`parse_perturb`, and :func:`time_warp` / :func:`perturb_sequence`, which apply
it to one ``(T, D)`` sequence. Only held-out sequences are perturbed
(:func:`mimetic.evaluation.symbols.evaluate_symbols`); training data never are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mimetic.errors import ConfigError

__all__ = ["Perturbation", "parse_perturb", "time_warp", "perturb_sequence"]


@dataclass(frozen=True)
class Perturbation:
    """Perturbation of held-out sequences.

    Attributes:
        noise: std of Gaussian joint noise [rad] (i.i.d. per frame and joint).
        warp: strength of the random time warp (0 = none); see :func:`time_warp`.
    """

    noise: float = 0.0
    warp: float = 0.0

    def to_dict(self) -> dict[str, float]:
        """JSON form."""
        return {"noise": self.noise, "warp": self.warp}


def parse_perturb(text: str | None) -> Perturbation | None:
    """Parse ``"NOISE[,WARP]"`` (e.g. ``"0.05,0.2"``); None or empty -> None.

    Raises:
        ConfigError: not one or two non-negative finite numbers.
    """
    if text is None or not str(text).strip():
        return None
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) > 2:
        raise ConfigError(f"expected NOISE[,WARP], got {text!r}", field="--perturb")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"expected numbers NOISE[,WARP] (rad, strength), got {text!r}",
                          field="--perturb") from None
    if any(not np.isfinite(v) or v < 0 for v in vals):
        raise ConfigError(f"expected non-negative finite numbers, got {text!r}",
                          field="--perturb")
    return Perturbation(noise=vals[0], warp=vals[1] if len(vals) > 1 else 0.0)


def time_warp(x: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """Random smooth monotone time warp of ``x`` (T, D).

    The playback rate is ``exp(strength * r(s))`` along the normalised time ``s`` in [0, 1],
    with ``r`` a random sum of three low-frequency sinusoids (unit-scale, random phases), so
    the warp is smooth and strictly monotone; the overall duration also changes by a factor
    ``exp(strength * u)``, ``u ~ U(-1, 1)`` (at least 2 frames are kept). Frames are linearly
    interpolated. ``strength = 0`` returns a copy.
    """
    x = np.asarray(x, dtype=np.float64)
    if strength <= 0:
        return x.copy()
    T = x.shape[0]
    n_out = max(2, int(round(T * np.exp(strength * rng.uniform(-1.0, 1.0)))))
    s = np.linspace(0.0, 1.0, 256)
    amp = rng.standard_normal(3) / np.sqrt(3.0)
    phase = rng.uniform(0.0, 2 * np.pi, 3)
    r = sum(a * np.sin(2 * np.pi * (k + 1) * s / 2 + p) for k, (a, p) in
            enumerate(zip(amp, phase, strict=True)))
    rate = np.exp(strength * r)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s))])
    phi /= phi[-1]
    src = np.interp(np.linspace(0.0, 1.0, n_out), s, phi) * (T - 1)
    i0 = np.clip(np.floor(src).astype(int), 0, max(T - 2, 0))
    i1 = np.minimum(i0 + 1, T - 1)
    f = (src - i0)[:, None]
    return (1.0 - f) * x[i0] + f * x[i1]


def perturb_sequence(x: np.ndarray, rng: np.random.Generator, p: Perturbation) -> np.ndarray:
    """Time-warp (strength ``p.warp``) then add joint noise (std ``p.noise`` [rad])."""
    y = time_warp(x, rng, p.warp)
    if p.noise > 0:
        y = y + rng.normal(0.0, p.noise, size=y.shape)
    return y
