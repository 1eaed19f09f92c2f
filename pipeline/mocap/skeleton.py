"""The skeleton: bones, their rest directions and lengths, axes, dofs and the tree.

A :class:`Skeleton` is what an ASF file describes, converted once to metres and radians. Bone 0
is always the root; the other bones keep the order of the ASF ``:bonedata`` section, which is
also the order of every per-bone array here and in :class:`~pipeline.kinematics.fk.Poses`.

Channel layout: every bone's degrees of freedom, in the order the file lists them (for the root:
its ``order`` tokens, lower-cased), are concatenated into one channel vector, so a motion is a
dense ``(F, C)`` array. ``rx ry rz`` are rotations (radians), ``tx ty tz`` translations and ``l``
a length change (metres).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from pipeline.rotations import euler_to_quat

ROTATION_DOFS = ("rx", "ry", "rz")
TRANSLATION_DOFS = ("tx", "ty", "tz")
DOF_TOKENS = ROTATION_DOFS + TRANSLATION_DOFS + ("l",)

INCH_M = 0.0254
"""Metres per inch: an Acclaim length unit is ``1 / (:units length)`` inches."""


def _readonly(a: NDArray) -> NDArray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A bone tree with rest pose, in metres and radians.

    Arrays are indexed by bone, root first (``J`` bones including the root).

    Attributes
    ----------
    bone_names : tuple of str, (J,)
        ``"root"`` then the ASF bones in file order.
    parents : (J,) int64
        Index of each bone's parent; -1 for the root.
    directions : (J, 3) float64
        Unit rest direction of each bone in world axes (zero for zero-length bones and the root).
    lengths_m : (J,) float64
        Rest length in metres.
    axis_angles : (J, 3) float64
        The ASF ``axis`` angles in radians, in the order given by ``axis_orders``. For the root,
        the ``orientation`` angles.
    axis_orders : tuple of str, (J,)
        Lower-case axis sequences of ``axis_angles`` (``"xyz"`` means Rz @ Ry @ Rx).
    dofs : tuple of tuple of str, (J,)
        Each bone's channels in file order; for the root, its ``order`` tokens lower-cased.
    limits : tuple of (n_dof, 2) float64 arrays
        Lower and upper limit per dof (radians or metres); ``(-inf, inf)`` where none is given.
    root_position_m : (3,) float64
        The ``:root`` ``position``, metres.
    unit_m : float
        Metres per file length unit (``0.0254 / (:units length)``; CMU: 0.056444).
    angle_unit : str
        ``"deg"`` or ``"rad"``, as the ASF ``:units`` said (default degrees).
    name, version, documentation : str
        Header fields of the ASF (may be empty).
    bodymass, cofmass : (J,) float64
        The optional per-bone values, NaN where absent.
    ids : (J,) int64
        ASF bone ids (0 for the root).
    source : str
        Where it was read from, for messages.
    bvh : BvhLayout, optional
        For a skeleton read from BVH: the file's joint names, channels and offsets
        (:mod:`pipeline.mocap.bvh`).
    """

    bone_names: tuple[str, ...]
    parents: NDArray[np.int64]
    directions: NDArray[np.float64]
    lengths_m: NDArray[np.float64]
    axis_angles: NDArray[np.float64]
    axis_orders: tuple[str, ...]
    dofs: tuple[tuple[str, ...], ...]
    limits: tuple[NDArray[np.float64], ...]
    root_position_m: NDArray[np.float64]
    unit_m: float = INCH_M
    angle_unit: str = "deg"
    name: str = ""
    version: str = ""
    documentation: str = ""
    bodymass: NDArray[np.float64] | None = None
    cofmass: NDArray[np.float64] | None = None
    ids: NDArray[np.int64] | None = None
    source: str = "<memory>"
    units: dict[str, str] = field(default_factory=dict)
    bvh: object | None = None  # a BvhLayout for a skeleton read from BVH (how its joints map back)

    def __post_init__(self) -> None:
        n = len(self.bone_names)
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        put("parents", _readonly(np.asarray(self.parents, dtype=np.int64)))
        put("directions", _readonly(np.asarray(self.directions, dtype=np.float64).reshape(n, 3)))
        put("lengths_m", _readonly(np.asarray(self.lengths_m, dtype=np.float64).reshape(n)))
        put("axis_angles", _readonly(np.asarray(self.axis_angles, dtype=np.float64).reshape(n, 3)))
        put("root_position_m", _readonly(np.asarray(self.root_position_m, dtype=np.float64).reshape(3)))
        nan = np.full(n, np.nan)
        put("bodymass", _readonly(nan if self.bodymass is None else self.bodymass))
        put("cofmass", _readonly(nan if self.cofmass is None else self.cofmass))
        put("ids", _readonly(np.arange(n) if self.ids is None else np.asarray(self.ids, dtype=np.int64)))
        put("limits", tuple(_readonly(np.asarray(lim, dtype=np.float64).reshape(-1, 2)) for lim in self.limits))
        if not (len(self.parents) == len(self.axis_orders) == len(self.dofs) == len(self.limits) == n):
            raise ValueError("per-bone fields of a Skeleton must all have one entry per bone")
        if n == 0 or self.bone_names[0] != "root" or self.parents[0] != -1:
            raise ValueError("bone 0 of a Skeleton must be the root, with parent -1")

    # ----------------------------------------------------------------- lookups
    @property
    def n_bones(self) -> int:
        """Number of bones J, the root included."""
        return len(self.bone_names)

    @cached_property
    def index(self) -> dict[str, int]:
        """Bone name -> bone index."""
        return {name: i for i, name in enumerate(self.bone_names)}

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """Child indices of each bone, in bone order."""
        kids: list[list[int]] = [[] for _ in self.bone_names]
        for j, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(j)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def depth(self) -> NDArray[np.int64]:
        """Number of bones between each bone and the root (root: 0); ``(J,)``."""
        d = np.zeros(self.n_bones, dtype=np.int64)
        for j in self.topological_order[1:]:
            d[j] = d[self.parents[j]] + 1
        d.setflags(write=False)
        return d

    @cached_property
    def topological_order(self) -> tuple[int, ...]:
        """Bone indices with every parent before its children (breadth first from the root)."""
        order, queue = [], [0]
        while queue:
            j = queue.pop(0)
            order.append(j)
            queue.extend(self.children[j])
        return tuple(order)

    @cached_property
    def levels(self) -> tuple[NDArray[np.int64], ...]:
        """Bones grouped by depth (root excluded): FK runs one batched step per level."""
        return tuple(np.flatnonzero(self.depth == d) for d in range(1, int(self.depth.max(initial=0)) + 1))

    # ---------------------------------------------------------- channel layout
    @cached_property
    def channel_offsets(self) -> NDArray[np.int64]:
        """Start of each bone's channels in the channel vector; ``(J + 1,)``, last = C."""
        off = np.zeros(self.n_bones + 1, dtype=np.int64)
        np.cumsum([len(d) for d in self.dofs], out=off[1:])
        off.setflags(write=False)
        return off

    @property
    def n_channels(self) -> int:
        """Total number of channels C."""
        return int(self.channel_offsets[-1])

    def channel_slice(self, bone: int | str) -> slice:
        """The channels of one bone (by index or name)."""
        j = self.index[bone] if isinstance(bone, str) else int(bone)
        return slice(int(self.channel_offsets[j]), int(self.channel_offsets[j + 1]))

    @cached_property
    def channel_names(self) -> tuple[str, ...]:
        """``"bone.dof"`` for every channel, in channel order."""
        return tuple(f"{b}.{d}" for b, dofs in zip(self.bone_names, self.dofs) for d in dofs)

    @cached_property
    def rotation_seqs(self) -> tuple[str, ...]:
        """Each bone's rotational dofs as an axis sequence in file order, e.g. ``"xz"``."""
        return tuple("".join(d[1] for d in dofs if d in ROTATION_DOFS) for dofs in self.dofs)

    @cached_property
    def rotation_channels(self) -> tuple[NDArray[np.int64], ...]:
        """Channel indices of each bone's rotational dofs, in the order of ``rotation_seqs``."""
        return tuple(
            np.array([self.channel_offsets[j] + k for k, d in enumerate(dofs) if d in ROTATION_DOFS], dtype=np.int64)
            for j, dofs in enumerate(self.dofs)
        )

    @cached_property
    def translation_channels(self) -> NDArray[np.int64]:
        """``(J, 3)`` channel index of tx, ty, tz per bone, -1 where the bone lacks it."""
        out = np.full((self.n_bones, 3), -1, dtype=np.int64)
        for j, dofs in enumerate(self.dofs):
            for k, d in enumerate(dofs):
                if d in TRANSLATION_DOFS:
                    out[j, TRANSLATION_DOFS.index(d)] = self.channel_offsets[j] + k
        out.setflags(write=False)
        return out

    @cached_property
    def length_channels(self) -> NDArray[np.int64]:
        """``(J,)`` channel index of each bone's ``l`` dof, -1 where it has none."""
        out = np.full(self.n_bones, -1, dtype=np.int64)
        for j, dofs in enumerate(self.dofs):
            if "l" in dofs:
                out[j] = self.channel_offsets[j] + dofs.index("l")
        out.setflags(write=False)
        return out

    @cached_property
    def rotation_groups(self) -> tuple[tuple[str, NDArray[np.int64], NDArray[np.int64]], ...]:
        """Bones with the same rotation sequence, for batched conversion.

        Tuples ``(seq, bones (n,), channels (n, len(seq)))`` for every non-empty ``seq``.
        """
        groups: dict[str, list[int]] = {}
        for j, seq in enumerate(self.rotation_seqs):
            if seq:
                groups.setdefault(seq, []).append(j)
        return tuple(
            (seq, np.array(b, dtype=np.int64), np.stack([self.rotation_channels[j] for j in b]))
            for seq, b in groups.items()
        )

    @cached_property
    def is_angle_channel(self) -> NDArray[np.bool_]:
        """``(C,)`` True where a channel is a rotation (radians)."""
        out = np.array([d in ROTATION_DOFS for dofs in self.dofs for d in dofs], dtype=bool)
        out.setflags(write=False)
        return out

    # ----------------------------------------------------------- rest frames
    @cached_property
    def axis_quats(self) -> NDArray[np.float64]:
        """``(J, 4)`` rotation C of each bone's ``axis`` (root: its ``orientation``)."""
        q = np.stack([euler_to_quat(a, s) for a, s in zip(self.axis_angles, self.axis_orders)])
        q.setflags(write=False)
        return q

    @cached_property
    def rest_offsets_m(self) -> NDArray[np.float64]:
        """``(J, 3)`` rest bone vectors ``length * direction`` in metres."""
        v = self.directions * self.lengths_m[:, None]
        v.setflags(write=False)
        return v

    def replace(self, **changes) -> Skeleton:
        """A copy with some fields changed (cached values are recomputed)."""
        return dataclasses.replace(self, **changes)
