"""BVH files: read and write the hierarchy (joints, offsets, channel orders) and the motion.

A BVH file is a HIERARCHY section (nested ROOT / JOINT blocks with OFFSET, CHANNELS and
optional "End Site" blocks) followed by a MOTION section (frame count, frame time, then one line
of channel values per frame). Rotation channels are Euler angles in degrees applied in the order
listed (intrinsic), which is what `rotations.euler_to_matrix` implements.

`model_rotvecs` turns a parsed file into the model's motion representation: for each of the 12
model joints the rotation vector of its local rotation relative to the file's rest pose (all
channels zero). `model_motion_to_bvh` does the reverse with the trainer's Takeuchi skeleton.

Errors are `BvhError`s whose message names the file and the problem, so a bad corpus file gives a
one-line diagnosis instead of a traceback.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gesticulate_trainer import rotations, skeleton

ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
VALID_CHANNELS = ROTATION_CHANNELS + POSITION_CHANNELS
MAX_FRAME_TIME_S = 1.0


class BvhError(ValueError):
    """A BVH file could not be read or does not fit the model; the message names the file."""


@dataclass
class BvhJoint:
    """One joint of a BVH hierarchy."""

    name: str
    parent: int
    offset_cm: np.ndarray
    channels: list[str]
    end_offsets_cm: list[np.ndarray] = field(default_factory=list)

    @property
    def rotation_order(self) -> str:
        """The rotation channel order, e.g. "ZXY" ("" when the joint has no rotation)."""
        return "".join(c[0] for c in self.channels if c in ROTATION_CHANNELS)


@dataclass
class Bvh:
    """A parsed BVH file: joints in file order (parents before children) and motion values."""

    joints: list[BvhJoint]
    frame_time_s: float
    motion: np.ndarray  # (frames, total channels), in file column order
    source: str = "<memory>"

    @property
    def frame_count(self) -> int:
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time_s

    def joint_index(self, name: str) -> int:
        for i, joint in enumerate(self.joints):
            if joint.name == name:
                return i
        raise BvhError(f"{self.source}: no joint named {name!r}")

    def channel_start(self, joint_index: int) -> int:
        """Column of the joint's first channel in `motion`."""
        return sum(len(j.channels) for j in self.joints[:joint_index])

    def channel_values(self, joint_index: int, kinds: tuple[str, ...]) -> tuple[str, np.ndarray]:
        """The joint's channels of the given kinds, in file order: (axis letters, (frames, n))."""
        start = self.channel_start(joint_index)
        joint = self.joints[joint_index]
        cols = [start + k for k, c in enumerate(joint.channels) if c in kinds]
        letters = "".join(joint.channels[k][0] for k, c in enumerate(joint.channels) if c in kinds)
        return letters, self.motion[:, cols]

    def local_matrices(self) -> np.ndarray:
        """Local rotation matrices (frames, joints, 3, 3) of every joint."""
        out = np.tile(np.eye(3), (self.frame_count, len(self.joints), 1, 1))
        for i in range(len(self.joints)):
            order, values = self.channel_values(i, ROTATION_CHANNELS)
            if len(order) == 3:
                out[:, i] = rotations.euler_to_matrix(values, order)
            else:
                for k, axis in enumerate(order):
                    angle = np.deg2rad(values[:, k])
                    out[:, i] = out[:, i] @ rotations.axis_matrix("XYZ".index(axis), angle)
        return out

    def root_positions_cm(self) -> np.ndarray:
        """(frames, 3) translation channels of the root added to its offset."""
        order, values = self.channel_values(0, POSITION_CHANNELS)
        out = np.tile(self.joints[0].offset_cm, (self.frame_count, 1))
        for k, axis in enumerate(order):
            out[:, "XYZ".index(axis)] = values[:, k]
        return out


def _tokens(text: str) -> list[tuple[str, int]]:
    out = []
    for line_no, line in enumerate(text.splitlines(), start=1):
        out.extend((tok, line_no) for tok in line.split())
    return out


class _Parser:
    def __init__(self, text: str, source: str) -> None:
        self.tokens = _tokens(text)
        self.pos = 0
        self.source = source
        self.joints: list[BvhJoint] = []

    def error(self, message: str) -> BvhError:
        line = self.tokens[min(self.pos, len(self.tokens) - 1)][1] if self.tokens else 0
        return BvhError(f"{self.source}: line {line}: {message}")

    def next(self, what: str) -> str:
        if self.pos >= len(self.tokens):
            raise self.error(f"unexpected end of file, expected {what}")
        tok = self.tokens[self.pos][0]
        self.pos += 1
        return tok

    def expect(self, word: str) -> None:
        tok = self.next(repr(word))
        if tok != word:
            self.pos -= 1
            raise self.error(f"expected {word!r}, found {tok!r}")

    def number(self, what: str) -> float:
        tok = self.next(what)
        try:
            return float(tok)
        except ValueError:
            self.pos -= 1
            raise self.error(f"expected a number for {what}, found {tok!r}") from None

    def offset(self) -> np.ndarray:
        self.expect("OFFSET")
        return np.array([self.number("OFFSET") for _ in range(3)])

    def joint(self, parent: int) -> None:
        name = self.next("a joint name")
        self.expect("{")
        index = len(self.joints)
        joint = BvhJoint(name=name, parent=parent, offset_cm=self.offset(), channels=[])
        self.joints.append(joint)
        if self.pos < len(self.tokens) and self.tokens[self.pos][0] == "CHANNELS":
            self.pos += 1
            count_tok = self.next("a channel count")
            if not count_tok.isdigit():
                self.pos -= 1
                raise self.error(f"expected a channel count, found {count_tok!r}")
            for _ in range(int(count_tok)):
                channel = self.next("a channel name")
                if channel not in VALID_CHANNELS:
                    self.pos -= 1
                    raise self.error(f"unknown channel {channel!r} in joint {name!r}")
                joint.channels.append(channel)
        while True:
            tok = self.next("'}'")
            if tok == "}":
                return
            if tok == "JOINT":
                self.joint(index)
            elif tok == "End":
                self.expect("Site")
                self.expect("{")
                joint.end_offsets_cm.append(self.offset())
                self.expect("}")
            else:
                self.pos -= 1
                raise self.error(f"unexpected {tok!r} in joint {name!r}")

    def hierarchy(self) -> list[BvhJoint]:
        self.expect("HIERARCHY")
        self.expect("ROOT")
        self.joint(-1)
        names = [j.name for j in self.joints]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise BvhError(f"{self.source}: duplicate joint names {dupes}")
        return self.joints


def parse_bvh(text: str, source: str = "<memory>", require_motion: bool = True) -> Bvh:
    """Parses BVH text. Without a MOTION section (a bare hierarchy) the motion has 0 frames,
    unless `require_motion`."""
    head, sep, tail = text.partition("MOTION")
    parser = _Parser(head, source)
    joints = parser.hierarchy()
    if parser.pos != len(parser.tokens):
        raise parser.error(f"unexpected {parser.tokens[parser.pos][0]!r} after the hierarchy")
    channel_count = sum(len(j.channels) for j in joints)
    if not sep:
        if require_motion:
            raise BvhError(f"{source}: no MOTION section")
        return Bvh(joints, skeleton.FRAME_TIME_S, np.zeros((0, channel_count)), source)
    lines = tail.splitlines()
    header_line = head.count("\n") + 1
    fields: dict[str, str] = {}
    k = 0
    while k < len(lines) and len(fields) < 2:
        line = lines[k].strip()
        k += 1
        if not line:
            continue
        key, colon, value = line.partition(":")
        if not colon or key.strip() not in ("Frames", "Frame Time"):
            raise BvhError(
                f"{source}: line {header_line + k - 1}: expected 'Frames:' and 'Frame Time:', "
                f"found {line!r}"
            )
        fields[key.strip()] = value.strip()
    try:
        frames = int(fields["Frames"])
        frame_time_s = float(fields["Frame Time"])
    except (KeyError, ValueError):
        raise BvhError(f"{source}: bad MOTION header {fields}") from None
    if not (0.0 < frame_time_s <= MAX_FRAME_TIME_S) or not np.isfinite(frame_time_s):
        raise BvhError(f"{source}: wrong frame time {frame_time_s} s (want 0 < t <= 1 s)")
    rows = [ln for ln in lines[k:] if ln.strip()]
    if len(rows) != frames:
        raise BvhError(f"{source}: header says {frames} frames, file has {len(rows)} frame lines")
    try:
        values = np.array(" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        raise BvhError(f"{source}: non-numeric value in the MOTION data") from None
    if values.size != frames * channel_count:
        for i, row in enumerate(rows):
            if len(row.split()) != channel_count:
                raise BvhError(
                    f"{source}: frame {i} has {len(row.split())} values, the hierarchy has "
                    f"{channel_count} channels"
                )
    if not np.all(np.isfinite(values)):
        raise BvhError(f"{source}: MOTION data has non-finite values")
    return Bvh(joints, frame_time_s, values.reshape(frames, channel_count), source)


def read_bvh(path: Path, require_motion: bool = True) -> Bvh:
    """Reads a BVH file (or, with `require_motion=False`, a bare HIERARCHY)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise BvhError(f"{path}: cannot read: {error.strerror}") from None
    return parse_bvh(text, str(path), require_motion)


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.6f}" for x in v)


def format_bvh(bvh: Bvh) -> str:
    """BVH text of a parsed file (tabs for indentation, 6 decimals)."""
    out = io.StringIO()
    out.write("HIERARCHY\n")
    children: dict[int, list[int]] = {i: [] for i in range(-1, len(bvh.joints))}
    for i, joint in enumerate(bvh.joints):
        children[joint.parent].append(i)

    def write_joint(i: int, depth: int) -> None:
        joint = bvh.joints[i]
        pad = "\t" * depth
        out.write(f"{pad}{'ROOT' if joint.parent < 0 else 'JOINT'} {joint.name}\n{pad}{{\n")
        out.write(f"{pad}\tOFFSET {_fmt(joint.offset_cm)}\n")
        if joint.channels:
            out.write(f"{pad}\tCHANNELS {len(joint.channels)} {' '.join(joint.channels)}\n")
        for c in children[i]:
            write_joint(c, depth + 1)
        for end in joint.end_offsets_cm:
            out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {_fmt(end)}\n{pad}\t}}\n")
        out.write(f"{pad}}}\n")

    for root in children[-1]:
        write_joint(root, 0)
    out.write(f"MOTION\nFrames: {bvh.frame_count}\nFrame Time: {bvh.frame_time_s:.8f}\n")
    if bvh.frame_count:
        np.savetxt(out, bvh.motion, fmt="%.6f", delimiter=" ")
    return out.getvalue()


def write_bvh(path: Path, bvh: Bvh) -> None:
    Path(path).write_text(format_bvh(bvh), encoding="utf-8")


# Other names the model joints go by in common BVH files (lower case, without namespace
# prefixes), the same table as the Rust reader's (crates/gesture-model/src/bvh.rs).
ALIASES: tuple[tuple[str, ...], ...] = (
    ("spine", "abdomen", "spine0", "b_spine0", "lowerback"),
    ("spine1", "chest", "spine2", "b_spine1", "upperback", "thorax"),
    ("neck", "neck1", "b_neck0", "lowerneck"),
    ("head", "b_head"),
    ("leftshoulder", "lcollar", "leftcollar", "lclavicle", "b_l_shoulder"),
    ("leftarm", "lshldr", "leftupperarm", "lhumerus", "b_l_arm"),
    ("leftforearm", "lforearm", "leftlowerarm", "lradius", "b_l_forearm"),
    ("lefthand", "lhand", "lwrist", "b_l_wrist"),
    ("rightshoulder", "rcollar", "rightcollar", "rclavicle", "b_r_shoulder"),
    ("rightarm", "rshldr", "rightupperarm", "rhumerus", "b_r_arm"),
    ("rightforearm", "rforearm", "rightlowerarm", "rradius", "b_r_forearm"),
    ("righthand", "rhand", "rwrist", "b_r_wrist"),
)


def _normalised(name: str) -> str:
    """`mixamorig:LeftArm` -> `leftarm`."""
    return name.replace("|", ":").rsplit(":", 1)[-1].lower()


def map_model_joints(bvh: Bvh) -> list[int]:
    """Index in `bvh.joints` of each model joint: its exact name first, then an alias.

    Every model joint must be found, with three rotation channels; the error names the file
    and the joints that are missing.
    """
    names = [_normalised(j.name) for j in bvh.joints]
    sources: list[int | None] = []
    for model_name, aliases in zip(skeleton.MODEL_JOINTS, ALIASES, strict=True):
        candidates = (model_name.lower(), *aliases)
        found = next((names.index(c) for c in candidates if c in names), None)
        # An alias may pick a joint already taken by the exact name of another model joint.
        sources.append(None if found in sources else found)
    missing = [n for n, s in zip(skeleton.MODEL_JOINTS, sources, strict=True) if s is None]
    if missing:
        raise BvhError(f"{bvh.source}: joints missing from the skeleton: {', '.join(missing)}")
    out = [int(s) for s in sources if s is not None]
    for name, i in zip(skeleton.MODEL_JOINTS, out, strict=True):
        joint = bvh.joints[i]
        if len(joint.rotation_order) != 3:
            raise BvhError(
                f"{bvh.source}: joint {joint.name!r} (model {name}) has rotation channels "
                f"{joint.rotation_order!r}, want three"
            )
    return out


def faces_plus_z(bvh: Bvh) -> bool:
    """Whether the file's rest pose faces +Z (its left arm points to +X, like CMU's), rather
    than -Z like the Takeuchi skeleton the model uses."""
    sources = map_model_joints(bvh)
    arm = sources[skeleton.model_joint_index("LeftArm")]
    # The left arm's rest direction: the offsets from the shoulder joint down to the wrist.
    total = np.zeros(3)
    i = sources[skeleton.model_joint_index("LeftHand")]
    while i != arm and i >= 0:
        total += bvh.joints[i].offset_cm
        i = bvh.joints[i].parent
    return bool(total[0] > 0)


def model_rotvecs(bvh: Bvh) -> np.ndarray:
    """Motion (frames, 12, 3) of the model joints: rotation vectors relative to the rest pose.

    As in the Rust reader, a BVH rest pose has every rotation at zero, so a joint's world
    rotation is its rotation relative to rest; each model joint's local rotation is taken
    relative to its nearest mapped model ancestor (the root for Spine), which folds in
    intermediate joints the model lacks (e.g. Spine2, Neck1). The root's own rotation is not
    part of the model. A file whose rest pose faces +Z (left arm along +X, as in CMU captures)
    is turned half way round about Y so that it faces -Z like the model's skeleton (the Rust
    reader does not do this turn).
    """
    sources = map_model_joints(bvh)
    local = bvh.local_matrices()
    world = np.empty_like(local)
    for i, joint in enumerate(bvh.joints):
        world[:, i] = local[:, i] if joint.parent < 0 else world[:, joint.parent] @ local[:, i]
    root = next(i for i, j in enumerate(bvh.joints) if j.parent < 0)
    out = np.empty((bvh.frame_count, skeleton.JOINT_COUNT, 3))
    for j, i in enumerate(sources):
        parent = skeleton.SKELETON[j + 1].parent
        ref = root if parent == 0 else sources[parent - 1]
        relative = np.swapaxes(world[:, ref], -1, -2) @ world[:, i]
        out[:, j] = rotations.matrix_to_rotvec(relative)
    if faces_plus_z(bvh):
        # Conjugating by a half turn about Y maps a rotation vector (x, y, z) to (-x, y, -z).
        out *= np.array([-1.0, 1.0, -1.0])
    return out


def model_skeleton_bvh(frame_time_s: float = skeleton.FRAME_TIME_S) -> Bvh:
    """An empty BVH of the trainer's Takeuchi skeleton (ZXY rotation channels everywhere)."""
    channels = [f"{a}rotation" for a in skeleton.TAKEUCHI_ROTATION_ORDER]
    joints = [
        BvhJoint(
            name=j.name,
            parent=j.parent,
            offset_cm=np.array(j.offset_cm),
            channels=list(channels),
            end_offsets_cm=[np.array(j.end_cm)] if j.end_cm is not None else [],
        )
        for j in skeleton.SKELETON
    ]
    return Bvh(joints, frame_time_s, np.zeros((0, 3 * len(joints))))


def model_motion_to_bvh(rotvecs: np.ndarray, frame_time_s: float = skeleton.FRAME_TIME_S) -> Bvh:
    """A BVH of the model skeleton from (frames, 12, 3) or (frames, 36) rotation vectors.

    The root stays at rest; Euler angles are unwrapped over time so the file has no 360-degree
    jumps.
    """
    rotvecs = np.asarray(rotvecs, dtype=np.float64).reshape(len(rotvecs), skeleton.JOINT_COUNT, 3)
    bvh = model_skeleton_bvh(frame_time_s)
    euler = rotations.rotvec_to_euler(rotvecs, skeleton.TAKEUCHI_ROTATION_ORDER)
    euler = np.rad2deg(np.unwrap(np.deg2rad(euler), axis=0))
    motion = np.zeros((len(rotvecs), 3 * len(bvh.joints)))
    motion[:, 3:] = euler.reshape(len(rotvecs), -1)
    bvh.motion = motion
    return bvh
