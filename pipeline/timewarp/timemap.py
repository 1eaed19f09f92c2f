"""Time maps: which (fractional) input frame each output frame shows.

A :class:`TimeMap` is the sampled function ``t(j)``: output frame ``j`` (0-based row) shows the
input motion at frame row ``t[j]``, a float in ``[0, N - 1]``. Every kind of retiming is one:

- **keys** ``OLD:NEW``: the pose of input frame OLD appears at output frame NEW. The ends are
  pinned by default (0 -> 0 and N-1 -> M-1, M output frames); between the keys the map is
  piecewise linear (``curve="linear"``) or a monotone cubic (``"smooth"``, PCHIP as in scipy, a
  Fritsch-Carlson-type interpolant: the speed changes without kinks and never runs backwards).
- a global **speed** factor ``s`` (2 plays twice as fast: half the frames);
- a new frame **rate** (120 Hz to 30 Hz keeps every 4th pose).

They compose: keys shape the timeline at the input rate, then speed and rate sample it, so
``t(j) = keys(j * s * fps_in / fps_out)``. Speed and rate keep their step exact, so the last
output frame lands on or before the last input frame (within one output step).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline import limits
from pipeline.errors import InputError
from pipeline.timewarp.pchip import pchip

CURVES = ("linear", "smooth")
_EPS = 1e-9


def parse_key(text: str) -> tuple[int, int]:
    """``"160:150"`` -> ``(160, 150)``; anything else raises :class:`InputError`."""
    parts = str(text).split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        old, new = int(parts[0]), int(parts[1])
    except ValueError:
        raise InputError(f"expected a warp key OLD:NEW of two frame numbers (e.g. 160:150), got {text!r}") from None
    return old, new


def _fmt_key(k) -> str:
    return f"{int(k[0])}:{int(k[1])}"


@dataclass(frozen=True, eq=False)
class TimeMap:
    """Output frame -> input time.

    Attributes
    ----------
    times : (M,) float64
        Input frame row shown at each output frame, in ``[0, n_input - 1]``, non-decreasing.
    n_input : int
        Frames of the input motion, N.
    fps_in, fps_out : float
        Frame rates of input and output.
    keys : (K, 2) int64
        The ``(old, new)`` keys the map was built from, ends included (for plots; may be empty).
    curve : str
        How it was made: ``"linear"``, ``"smooth"``, ``"identity"``, ``"dtw"`` ...
    """

    times: NDArray[np.float64]
    n_input: int
    fps_in: float
    fps_out: float
    keys: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    curve: str = "linear"

    def __post_init__(self) -> None:
        t = np.array(self.times, dtype=np.float64, copy=True).reshape(-1)
        t.setflags(write=False)
        k = np.array(self.keys, dtype=np.int64, copy=True).reshape(-1, 2)
        k.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "keys", k)

    @property
    def n_output(self) -> int:
        return len(self.times)

    def speed(self) -> NDArray[np.float64]:
        """``(M,)`` playback speed relative to the original (1 = unchanged, 2 = twice as fast).

        The slope ``dt/dj`` in input frames per output frame, times ``fps_out / fps_in``.
        """
        if self.n_output < 2:
            return np.ones(self.n_output)
        return np.gradient(self.times) * (self.fps_out / self.fps_in)

    def key_frames(self) -> list[tuple[int, float]]:
        """``(old, j)`` for each interior key: the (fractional) output frame ``j`` that shows input
        frame ``old``, after any speed and frame-rate change. Keys the map never reaches are left out."""
        inner = self.keys[1:-1] if len(self.keys) > 2 else self.keys[:0]
        j = np.arange(self.n_output, dtype=np.float64)
        return [
            (int(old), float(np.interp(old, self.times, j)))
            for old, _ in inner
            if self.times[0] <= old <= self.times[-1]
        ]

    def to_table(self) -> NDArray[np.float64]:
        """``(M, 5)`` columns: output_frame, input_frame, output_time_s, input_time_s, speed."""
        j = np.arange(self.n_output)
        return np.column_stack([j, self.times, j / self.fps_out, self.times / self.fps_in, self.speed()])

    TABLE_COLUMNS = ("output_frame", "input_frame", "output_time_s", "input_time_s", "speed")

    def to_csv(self) -> str:
        rows = [",".join(self.TABLE_COLUMNS)]
        rows += [f"{int(r[0])},{r[1]:.9g},{r[2]:.9g},{r[3]:.9g},{r[4]:.9g}" for r in self.to_table()]
        return "\n".join(rows) + "\n"

    def to_json(self) -> str:
        return (
            json.dumps(
                {
                    "n_input": self.n_input,
                    "n_output": self.n_output,
                    "fps_in": self.fps_in,
                    "fps_out": self.fps_out,
                    "curve": self.curve,
                    "keys": [[int(a), int(b)] for a, b in self.keys],
                    "input_frame": [round(float(v), 9) for v in self.times],
                    "speed": [round(float(v), 9) for v in self.speed()],
                },
                indent=1,
            )
            + "\n"
        )


def _check_keys(keys: NDArray[np.int64], n_input: int, n_keyed: int) -> None:
    for old, new in keys:
        if not 0 <= old <= n_input - 1:
            raise InputError(f"warp key {old}:{new}: input frame {old} is outside the motion (frames 0..{n_input - 1})")
        if not 0 <= new <= n_keyed - 1:
            raise InputError(
                f"warp key {old}:{new}: output frame {new} is outside the output (frames 0..{n_keyed - 1})"
            )
    for a, b in zip(keys[:-1], keys[1:]):
        if not (b[0] > a[0] and b[1] > a[1]):
            raise InputError(
                f"warp key {_fmt_key(b)} after {_fmt_key(a)}: expected keys strictly increasing in both OLD and NEW "
                "(a warp cannot run backwards or hold time)"
            )


def key_curve(
    keys: ArrayLike,
    n_input: int,
    n_keyed: int | None = None,
    curve: str = "linear",
    pin_ends: bool = True,
):
    """The keyed timeline as a function ``u -> t`` (output frame at the input rate -> input frame).

    Returns ``(fn, knots)``: ``fn`` evaluates at any array of ``u`` and ``knots`` is the
    ``(K, 2)`` ``(old, new)`` table it interpolates (ends included when pinned).
    """
    if curve not in CURVES:
        raise InputError(f"expected warp curve 'linear' or 'smooth', got {curve!r}")
    if n_input < 2:
        raise InputError(f"expected a motion of at least 2 frames to warp, got {n_input}")
    n_keyed = n_input if n_keyed is None else int(n_keyed)
    if n_keyed < 2:
        raise InputError(f"expected at least 2 output frames, got {n_keyed}")
    k = np.array(keys, dtype=np.int64).reshape(-1, 2)
    k = k[np.lexsort((k[:, 1], k[:, 0]))] if len(k) else k
    _check_keys(k, n_input, n_keyed)
    if pin_ends:
        ends = np.array([[0, 0], [n_input - 1, n_keyed - 1]])
        for end in ends:
            clash = k[(k[:, 0] == end[0]) ^ (k[:, 1] == end[1])]
            if len(clash):
                raise InputError(
                    f"warp key {_fmt_key(clash[0])} moves a pinned end ({_fmt_key(end)}); "
                    "drop the key or set pin_ends: false"
                )
        k = np.unique(np.vstack([ends[:1], k, ends[1:]]), axis=0)
        _check_keys(k, n_input, n_keyed)
    if len(k) == 0:
        k = np.array([[0, 0]])
    new, old = k[:, 1].astype(np.float64), k[:, 0].astype(np.float64)

    if len(k) == 1:
        inner = lambda u: old[0] + (np.asarray(u, dtype=np.float64) - new[0])  # noqa: E731
    elif curve == "linear":
        inner = lambda u: np.interp(u, new, old)  # noqa: E731
    else:
        inner = pchip(new, old)

    def fn(u: ArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=np.float64)
        t = np.asarray(inner(np.clip(u, new[0], new[-1])), dtype=np.float64)
        # outside the keys (only without pinned ends): play at normal speed
        t = np.where(u < new[0], old[0] - (new[0] - u), t)
        t = np.where(u > new[-1], old[-1] + (u - new[-1]), t)
        return t

    return fn, k


def from_keys(
    keys: ArrayLike,
    n_input: int,
    n_output: int | None = None,
    curve: str = "linear",
    pin_ends: bool = True,
    speed: float = 1.0,
    fps_in: float = 120.0,
    fps_out: float | None = None,
) -> TimeMap:
    """A time map from ``(old, new)`` keys, then a speed factor and a frame rate.

    Parameters
    ----------
    keys : array_like, (K, 2) int
        ``(old, new)`` 0-based frame rows: input frame ``old`` shows at output frame ``new``
        (``new`` counted at the input rate, before ``speed`` and ``fps_out``).
    n_input : int
        Frames of the input motion.
    n_output : int, optional
        Length of the keyed timeline (default ``n_input``); the last input frame maps to its end.
    curve : {"linear", "smooth"}
    pin_ends : bool
        Add the keys 0:0 and (N-1):(n_output-1), and place the output frames so that the first
        and the last show them exactly (:func:`pinned_steps`). Without them, time runs at
        normal speed outside the keys.
    speed : float
        Global playback speed (> 0).
    fps_in, fps_out : float
        Frame rates; ``fps_out`` defaults to ``fps_in``.
    """
    fps_out = fps_in if fps_out is None else float(fps_out)
    if not (np.isfinite(speed) and speed > 0):
        raise InputError(f"expected a warp speed > 0, got {speed}")
    if not (np.isfinite(fps_in) and fps_in > 0 and np.isfinite(fps_out) and fps_out > 0):
        raise InputError(f"expected positive frame rates, got {fps_in} -> {fps_out}")
    fn, knots = key_curve(keys, n_input, n_output, curve, pin_ends)
    n_keyed = n_input if n_output is None else int(n_output)
    step = speed * fps_in / fps_out  # keyed-timeline frames per output frame
    what = f"speed {speed:g}, {fps_in:g} -> {fps_out:g} fps"
    u = pinned_steps(n_keyed, step, what) if pin_ends else uniform_steps(n_keyed, step, what)
    t = fn(u)
    bad = (t < -_EPS) | (t > n_input - 1 + _EPS)
    if np.any(bad):
        j = int(np.argmax(bad))
        culprit = knots[0] if u[j] < knots[0, 1] else knots[-1]
        raise InputError(
            f"warp key {_fmt_key(culprit)}: the map reaches input frame {t[j]:.3g} at output frame {j}, "
            f"outside the motion (0..{n_input - 1}); add a key or pin the ends"
        )
    t = np.clip(t, 0.0, n_input - 1)
    if len(np.array(keys).reshape(-1, 2)):
        label = curve
    else:
        label = "identity" if n_keyed == n_input and step == 1 else "uniform"
    return TimeMap(t, n_input, fps_in, fps_out, knots, label)


def pinned_steps(length: int, step: float, what: str) -> NDArray[np.float64]:
    """Where the output frames fall on a timeline of ``length`` frames when both ends are
    pinned: the first on 0 and the last on ``length - 1`` exactly, evenly spaced, as many as
    make the spacing nearest to ``step``. At an output rate that does not divide the input's
    (450 frames at 120 Hz to 30 fps: 449 / 4 = 112.25 steps), uniform steps would stop short of
    the last frame; these stretch the spacing a little instead (113 frames, 4.009 apart)."""
    m = np.floor((length - 1) / step + 0.5) + 1
    if m < 2:
        raise InputError(f"the warp leaves 1 output frame(s) ({what}); expected at least 2")
    if not m <= limits.FRAMES:
        raise InputError(f"the warp makes {m:.3g} output frames ({what}); expected at most {limits.FRAMES}")
    return np.linspace(0.0, length - 1, int(m))


def uniform_steps(length: int, step: float, what: str) -> NDArray[np.float64]:
    """``0, step, 2 step, ...`` up to ``length - 1`` (the last sample lands on or before it):
    where the output frames fall on a timeline of ``length`` frames. Fewer than two is an
    error; ``what`` says which speed and rate caused it."""
    m = np.floor((length - 1) / step + _EPS) + 1
    if not m <= limits.FRAMES:
        raise InputError(f"the warp makes {m:.3g} output frames ({what}); expected at most {limits.FRAMES}")
    m = int(m)
    if m < 2:
        raise InputError(f"the warp leaves {m} output frame(s) ({what}); expected at least 2")
    return np.arange(m) * step


def identity(n_input: int, fps: float = 120.0) -> TimeMap:
    """Every input frame once: ``t(j) = j``."""
    return TimeMap(np.arange(n_input, dtype=np.float64), n_input, fps, fps, np.zeros((0, 2)), "identity")
