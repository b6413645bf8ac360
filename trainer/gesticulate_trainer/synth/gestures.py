"""The procedural co-speech gesture generator.

Given the 20 fps model features of an utterance and a random generator, `generate` returns
speech-aligned upper-body motion on the Takeuchi skeleton and the labels of what it did. The
rules, in the order they are applied:

1. Prosody (`synth.prosody`): speech frames, phrases (speech between pauses of >= 0.4 s) and
   prosodic peaks (loudness plus pitch above the speaker's median, >= 0.3 s apart).
2. Gesture units: the peaks of each phrase are cut into groups of 1-4 consecutive peaks (a new
   group also starts after a gap > 1.2 s); each group is one gesture unit. A phrase without a
   peak gets a "still" unit. A unit whose first peak comes before its body parts are free
   (less than 0.5 s after the previous gesture released them) is dropped. Each unit draws a
   family from `FAMILY_PROBABILITIES`; with probability `FAMILY_PERSISTENCE` a unit repeats the
   family of the previous unit in the same phrase (speakers keep a gesture going through a
   phrase).
3. Phases (Kendon, McNeill): preparation (0.3-0.6 s, longer for long reaches: at most 120
   degrees a second on average) from wherever the body part is to the family's start pose;
   one stroke per peak, whose apex (end of the stroke, zero velocity) lands on the peak time
   plus a small anticipation jitter N(-20 ms, 15 ms) clipped to [-60, +30] ms; a post-stroke
   hold to the end of the unit (extended by 0.3-0.8 s with probability `P_LONG_HOLD`); and a
   retraction (0.45-0.75 s) to rest, unless the next unit uses the same body part and its
   first peak comes within 1.7 s, in which case the hold flows into its preparation
   (co-articulation). Preparations flow into their strokes without stopping. Transitions
   follow minimum-jerk profiles (`synth.tracks`).
4. Families (the modes of the corpus; `FAMILIES` gives their label ids):
   - still: no gesture while speaking (only idle motion);
   - beat: small up-down flicks of one hand (right 45%, left 25%) or both (30%) from a raised
     "ready" position in front of the belly, one flick per peak; 30% add a small head accent;
   - open: two-handed opening, hands gather in front then spread out and up, palms up, on the
     first peak; later peaks re-stroke with probability 0.5;
   - deictic: one arm (right 60%) reaches out to a random direction (point: from a cocked
     pose; or arc: a horizontal sweep), the torso turns and the head looks towards it;
   - nod: head nods (7-14 degrees) on each peak, arms at rest;
   - lean: the torso leans forward 5-10 degrees on the first peak (with a small two-handed
     "palms out" in half of the cases) and returns after the hold.
5. Every utterance draws an expressivity factor (0.75-1.15) that scales all gesture poses about
   rest, and every pose gets a few degrees of jitter, so no two units are identical.
6. Idle motion is added everywhere: breathing (torso, period 3.5-5 s) and slow sway of torso,
   head and arms (sums of sinusoids with 2.5-9 s periods, around a degree). In silence the body
   is at rest and moves only by this idle motion (hand speed of a few cm/s at most).

Everything random comes from the `numpy.random.Generator` passed in, so a seed reproduces a
take exactly, and different seeds give different (equally plausible) gestures for the same
utterance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gesticulate_trainer.skeleton import FPS
from gesticulate_trainer.synth import poses
from gesticulate_trainer.synth.prosody import Phrase, Prosody, analyse
from gesticulate_trainer.synth.tracks import KeyTrack

# Label ids: 0 is "no unit" (rest or idle); the rest are the gesture families.
FAMILIES: tuple[str, ...] = ("rest", "still", "beat", "open", "deictic", "nod", "lean")
FAMILY_PROBABILITIES: dict[str, float] = {
    "still": 0.12,
    "beat": 0.30,
    "open": 0.16,
    "deictic": 0.18,
    "nod": 0.12,
    "lean": 0.12,
}
FAMILY_PERSISTENCE = 0.35
P_LONG_HOLD = 0.3
COARTICULATION_GAP_S = 1.2
MAX_GROUP_GAP_S = 1.2
GROUP_SIZE_PROBABILITIES = (0.3, 0.3, 0.25, 0.15)  # 1, 2, 3 or 4 peaks per unit
APEX_JITTER_MEAN_S = -0.02
APEX_JITTER_SD_S = 0.015
APEX_JITTER_RANGE_S = (-0.06, 0.03)
MIN_STROKE_LEAD_S = 0.5
MIN_PREPARATION_S = 0.3
PREPARATION_SPEED_DEG_S = 120.0

TRACK_DIMS: dict[str, tuple[int, ...]] = {
    "torso": tuple(poses.PARAM_INDEX[p] for p in poses.TORSO_PARAMS),
    "head": tuple(poses.PARAM_INDEX[p] for p in poses.HEAD_PARAMS),
    "L": tuple(poses.PARAM_INDEX[f"L_{p}"] for p in poses.ARM_PARAMS),
    "R": tuple(poses.PARAM_INDEX[f"R_{p}"] for p in poses.ARM_PARAMS),
}


@dataclass
class GestureUnit:
    """One planned gesture: its family, variant, body parts, peaks and phase times (seconds)."""

    family: str
    variant: str
    phrase_start_s: float
    phrase_end_s: float
    peaks_s: list[float]
    tracks: tuple[str, ...] = ()
    apex_s: list[float] = field(default_factory=list)
    stroke_peaks_s: list[float] = field(default_factory=list)
    planned_apex_s: list[float] = field(default_factory=list)
    phases: list[tuple[str, float, float]] = field(default_factory=list)
    start_s: float = 0.0
    end_s: float = 0.0

    def to_json(self) -> dict:
        return {
            "family": self.family,
            "family_id": FAMILIES.index(self.family),
            "variant": self.variant,
            "tracks": list(self.tracks),
            "phrase_s": [round(self.phrase_start_s, 4), round(self.phrase_end_s, 4)],
            "peaks_s": [round(t, 4) for t in self.peaks_s],
            "stroke_peaks_s": [round(t, 4) for t in self.stroke_peaks_s],
            "apex_s": [round(t, 4) for t in self.apex_s],
            "start_s": round(self.start_s, 4),
            "end_s": round(self.end_s, 4),
            "phases": [[name, round(a, 4), round(b, 4)] for name, a, b in self.phases],
        }


@dataclass
class SynthMotion:
    """A generated take: model motion, the planner's parameters, units and prosody."""

    rotvecs: np.ndarray  # (frames, 12, 3) at `fps`
    params: np.ndarray  # (frames, PARAM_COUNT) degrees
    fps: float
    units: list[GestureUnit]
    prosody: Prosody
    expressivity: float

    def frame_labels(self, fps: float = FPS, frames: int | None = None) -> np.ndarray:
        """Family id per frame at `fps` (0 where no unit is active)."""
        frames = len(self.rotvecs) if frames is None else frames
        labels = np.zeros(frames, dtype=np.int64)
        t = np.arange(frames) / fps
        for unit in self.units:
            labels[(t >= unit.start_s) & (t < unit.end_s)] = FAMILIES.index(unit.family)
        return labels


def _choice(rng: np.random.Generator, options: dict[str, float]) -> str:
    names = list(options)
    p = np.array([options[n] for n in names])
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def _group_peaks(peaks_s: list[float], rng: np.random.Generator) -> list[list[float]]:
    groups: list[list[float]] = []
    size = 0
    for t in peaks_s:
        if not groups or len(groups[-1]) >= size or t - groups[-1][-1] > MAX_GROUP_GAP_S:
            groups.append([])
            size = 1 + int(rng.choice(4, p=GROUP_SIZE_PROBABILITIES))
        groups[-1].append(t)
    return groups


def plan_units(prosody: Prosody, rng: np.random.Generator) -> list[GestureUnit]:
    """Gesture units (family, variant, peaks) of an utterance, in time order."""
    units: list[GestureUnit] = []
    for phrase in prosody.phrases:
        units.extend(_plan_phrase(phrase, rng))
    return units


def choose_variant(unit: GestureUnit, rng: np.random.Generator) -> None:
    """Picks the unit's variant and the tracks (body parts) it moves."""
    if unit.family == "beat":
        hands = _choice(rng, {"R": 0.45, "L": 0.25, "both": 0.30})
        unit.variant = {"R": "right", "L": "left", "both": "both"}[hands]
        unit.tracks = ("L", "R") if hands == "both" else (hands,)
        if rng.random() < 0.3:
            unit.variant += "+head"
            unit.tracks = (*unit.tracks, "head")
    elif unit.family == "open":
        unit.variant, unit.tracks = "both", ("L", "R")
    elif unit.family == "deictic":
        side = _choice(rng, {"R": 0.6, "L": 0.4})
        kind = _choice(rng, {"point": 0.5, "arc": 0.5})
        unit.variant = f"{kind}-{'right' if side == 'R' else 'left'}"
        unit.tracks = (side, "torso", "head")
    elif unit.family == "nod":
        unit.variant, unit.tracks = "head", ("head",)
    elif unit.family == "lean":
        if rng.random() < 0.5:
            unit.variant, unit.tracks = "torso+arms", ("torso", "head", "L", "R")
        else:
            unit.variant, unit.tracks = "torso", ("torso", "head")
    else:
        unit.variant, unit.tracks = "", ()


def _plan_phrase(phrase: Phrase, rng: np.random.Generator) -> list[GestureUnit]:
    peaks_s = [p / FPS for p in phrase.peaks]
    if not peaks_s:
        return [GestureUnit("still", "", phrase.start_s, phrase.end_s, [])]
    out: list[GestureUnit] = []
    for group in _group_peaks(peaks_s, rng):
        if out and rng.random() < FAMILY_PERSISTENCE:
            family = out[-1].family
        else:
            family = _choice(rng, FAMILY_PROBABILITIES)
        out.append(GestureUnit(family, "", phrase.start_s, phrase.end_s, group))
        choose_variant(out[-1], rng)
    return out


class _Planner:
    """Turns units into key frames on the torso, head and arm tracks."""

    def __init__(self, rng: np.random.Generator, expressivity: float) -> None:
        self.rng = rng
        self.expressivity = expressivity
        rest = poses.rest_params()
        self.rest = {name: rest[list(dims)] for name, dims in TRACK_DIMS.items()}
        self.tracks = {name: KeyTrack(value) for name, value in self.rest.items()}
        self.away_from_rest: set[str] = set()  # tracks a unit left for the next to take over

    def retract_leftovers(self, keep: tuple[str, ...] = ()) -> None:
        """Retracts tracks still away from rest, except those in `keep`."""
        for n in sorted(self.away_from_rest - set(keep)):
            track = self.tracks[n]
            start = track.free_from_s()
            track.add(start + float(self.rng.uniform(0.45, 0.75)), self.rest[n])
        self.away_from_rest &= set(keep)

    # Poses ---------------------------------------------------------------------------------

    def arm(self, jitter_deg: float = 4.0, **values: float) -> np.ndarray:
        """An arm pose (ARM_PARAMS order) scaled about rest by the expressivity, with jitter."""
        rest = self.rest["L"]
        target = rest.copy()
        for k, v in values.items():
            target[poses.ARM_PARAMS.index(k)] = v
        target = target + self.rng.normal(0.0, jitter_deg, size=target.shape) * (target != rest)
        return rest + self.expressivity * (target - rest)

    def offset(self, track: str, **values: float) -> np.ndarray:
        names = {"torso": poses.TORSO_PARAMS, "head": poses.HEAD_PARAMS}[track]
        out = self.rest[track].copy()
        for k, v in values.items():
            out[names.index(k)] += self.expressivity * v
        return out

    # Timing helpers -------------------------------------------------------------------------

    def plan_apexes(self, unit: GestureUnit) -> None:
        """Jittered apex times; peaks too soon after the unit's body parts are free are dropped
        (a stroke needs MIN_STROKE_LEAD_S to get there)."""
        free = max((self.tracks[n].free_from_s() for n in unit.tracks), default=0.0)
        lo, hi = APEX_JITTER_RANGE_S
        jitter = np.clip(
            self.rng.normal(APEX_JITTER_MEAN_S, APEX_JITTER_SD_S, len(unit.peaks_s)), lo, hi
        )
        kept = [(p, p + j) for p, j in zip(unit.peaks_s, jitter, strict=True)]
        kept = [(p, a) for p, a in kept if a >= free + MIN_STROKE_LEAD_S]
        unit.peaks_s = [p for p, _ in kept]
        unit.planned_apex_s = [float(a) for _, a in kept]

    def apex_times(self, unit: GestureUnit) -> list[float]:
        return list(unit.planned_apex_s)

    def prepare(
        self, unit: GestureUnit, names: tuple[str, ...], pose: dict, stroke_start_s: float
    ) -> None:
        """Moves each named track to its start pose, arriving at `stroke_start_s`."""
        free = max(self.tracks[n].free_from_s() for n in names)
        # Long reaches take longer: at most PREPARATION_SPEED_DEG_S on average per parameter.
        distance_deg = max(float(np.abs(pose[n] - self.tracks[n].last_value).max()) for n in names)
        prep_s = max(float(self.rng.uniform(0.3, 0.6)), distance_deg / PREPARATION_SPEED_DEG_S)
        start = max(stroke_start_s - prep_s, free)
        unit.start_s = start
        if stroke_start_s - start < MIN_PREPARATION_S:
            return  # no time to prepare: the stroke starts from where the body part is
        for n in names:
            self.tracks[n].hold_until(start)
        for n in names:
            self.tracks[n].add(stroke_start_s, pose[n])
        unit.phases.append(("preparation", start, stroke_start_s))

    def stroke(self, unit: GestureUnit, names: tuple[str, ...], pose: dict, apex_s: float) -> None:
        start = max(self.tracks[n].last_time_s for n in names)
        for n in names:
            self.tracks[n].add(apex_s, pose[n], stop=True)
        unit.stroke_peaks_s.append(unit.peaks_s[unit.planned_apex_s.index(apex_s)])
        unit.apex_s.append(max(self.tracks[n].last_time_s for n in names))
        unit.phases.append(("stroke", start, unit.apex_s[-1]))

    def stroke_start(self, names: tuple[str, ...], apex_s: float, duration_s: float) -> float:
        free = max(self.tracks[n].free_from_s() for n in names)
        return max(apex_s - duration_s, free)

    # Families -------------------------------------------------------------------------------

    def beat(self, unit: GestureUnit) -> None:
        arms = tuple(t for t in unit.tracks if t in ("L", "R"))
        home = self.arm(**{"raise": 20, "front": 60, "twist": -8, "elbow": 75, "wrist": 0})
        amp = float(self.rng.uniform(0.7, 1.3)) * self.expressivity
        up = home + amp * _arm_delta(elbow=14, wrist=12, raise_=3)
        down = home + amp * _arm_delta(elbow=-8, wrist=-14)
        names = unit.tracks
        apexes = self.apex_times(unit)
        first_start = self.stroke_start(names, apexes[0], 0.2)
        start_pose = {a: up for a in arms} | {"head": self.rest["head"]}
        self.prepare(unit, names, start_pose, first_start)
        down_pose = {a: down for a in arms} | {"head": self.offset("head", head_pitch=4.0)}
        for k, apex in enumerate(apexes):
            if k > 0:
                last = unit.apex_s[-1]
                gap = apex - last
                if gap > 0.6:  # rebound to the ready position, then lift for the next beat
                    home_pose = {a: home for a in arms} | {"head": self.rest["head"]}
                    for n in names:
                        self.tracks[n].add(last + 0.25, home_pose[n])
                t_up = max(last + min(0.2, 0.45 * gap), apex - 0.22)
                # Quick successive beats are smaller, as they are in people.
                scale = min(1.0, gap / 0.5)
                lift = {a: home + scale * (up - home) for a in arms} | {"head": self.rest["head"]}
                for n in names:
                    self.tracks[n].add(t_up, lift[n])
                drop = {a: home + scale * (down - home) for a in arms}
                self.stroke(unit, names, down_pose | drop, apex)
                continue
            self.stroke(unit, names, down_pose, apex)
        t_home = unit.apex_s[-1] + 0.25
        for n in names:
            self.tracks[n].add(t_home, home if n in arms else self.rest["head"])

    def open(self, unit: GestureUnit) -> None:
        gather = self.arm(**{"raise": 22, "front": 72, "twist": 8, "elbow": 85, "wrist": 5})
        spread = self.arm(
            jitter_deg=2.0,
            **{
                "raise": float(self.rng.uniform(30, 45)),
                "front": float(self.rng.uniform(20, 40)),
                "twist": float(self.rng.uniform(-25, -5)),
                "elbow": float(self.rng.uniform(45, 65)),
                "pronation": -60.0,
                "wrist": -10.0,
                "shrug": float(self.rng.uniform(2, 6)),
            },
        )
        # A slightly asymmetric right arm looks less robotic.
        spread_r = spread + self.rng.normal(0.0, 3.0, size=spread.shape)
        names = unit.tracks
        apexes = self.apex_times(unit)
        self.prepare(
            unit, names, {"L": gather, "R": gather}, self.stroke_start(names, apexes[0], 0.3)
        )
        self.stroke(unit, names, {"L": spread, "R": spread_r}, apexes[0])
        for apex in apexes[1:]:
            if self.rng.random() < 0.5:
                lift = _arm_delta(elbow=8, wrist=6) * self.expressivity
                t_up = max(apex - 0.18, unit.apex_s[-1] + 0.1)
                self.tracks["L"].add(t_up, spread + lift)
                self.tracks["R"].add(t_up, spread_r + lift)
                self.stroke(unit, names, {"L": spread, "R": spread_r}, apex)

    def deictic(self, unit: GestureUnit) -> None:
        side = unit.tracks[0]
        kind = unit.variant.split("-")[0]
        front = float(self.rng.uniform(35, 85))
        raise_ = float(self.rng.uniform(55, 80))
        target = self.arm(
            jitter_deg=2.0,
            **{
                "raise": raise_,
                "front": front,
                "twist": float(self.rng.uniform(-10, 10)),
                "elbow": float(self.rng.uniform(8, 25)),
                "wrist": float(self.rng.uniform(-5, 10)),
                "shrug": float(self.rng.uniform(2, 5)),
            },
        )
        toward = 1.0 if side == "L" else -1.0  # positive twist and yaw turn to the left
        torso = self.offset("torso", spine_twist=toward * float(self.rng.uniform(4, 9)))
        head = self.offset(
            "head", head_yaw=toward * float(self.rng.uniform(8, 18)), head_pitch=-2.0
        )
        if kind == "point":
            start = self.arm(**{"raise": 35, "front": 45, "elbow": 100})
            stroke_s = 0.3
        else:
            start = self.arm(
                jitter_deg=2.0,
                **{"raise": raise_ - 15, "front": min(front + 35, 95), "elbow": 40, "twist": 10},
            )
            stroke_s = 0.45
        names = unit.tracks
        apexes = self.apex_times(unit)
        mid_torso = 0.5 * (torso + self.rest["torso"])
        self.prepare(
            unit,
            names,
            {side: start, "torso": mid_torso, "head": self.rest["head"]},
            self.stroke_start(names, apexes[0], stroke_s),
        )
        self.stroke(unit, names, {side: target, "torso": torso, "head": head}, apexes[0])
        for apex in apexes[1:]:
            if self.rng.random() < 0.5:
                t_back = max(apex - 0.2, unit.apex_s[-1] + 0.1)
                self.tracks[side].add(t_back, target + _arm_delta(elbow=12) * self.expressivity)
                self.stroke(unit, (side,), {side: target}, apex)

    def nod(self, unit: GestureUnit) -> None:
        names = unit.tracks
        amp = float(self.rng.uniform(7, 14))
        apexes = self.apex_times(unit)
        neutral = self.rest["head"]
        self.prepare(
            unit, names, {"head": neutral + 0.0}, self.stroke_start(names, apexes[0], 0.18)
        )
        for k, apex in enumerate(apexes):
            if k > 0:
                gap = apex - unit.apex_s[-1]
                self.tracks["head"].add(unit.apex_s[-1] + min(0.25, 0.5 * gap), neutral)
            pose = self.offset("head", head_pitch=amp * float(self.rng.uniform(0.8, 1.2)))
            self.stroke(unit, names, {"head": pose}, apex)
        self.tracks["head"].add(unit.apex_s[-1] + 0.3, neutral)

    def lean(self, unit: GestureUnit) -> None:
        names = unit.tracks
        lean = self.offset(
            "torso",
            spine_lean=float(self.rng.uniform(5, 10)),
            spine_side=float(self.rng.uniform(-3, 3)),
        )
        head = self.offset("head", head_pitch=-3.0)
        out = self.arm(**{"raise": 18, "front": 40, "twist": -15, "elbow": 45, "pronation": -40})
        apexes = self.apex_times(unit)
        start = {"torso": self.rest["torso"], "head": self.rest["head"]}
        start |= {"L": self.rest["L"], "R": self.rest["R"]}
        self.prepare(unit, names, start, self.stroke_start(names, apexes[0], 0.5))
        self.stroke(unit, names, {"torso": lean, "head": head, "L": out, "R": out}, apexes[0])

    # Holds and retraction -------------------------------------------------------------------

    def finish(self, unit: GestureUnit, next_unit: GestureUnit | None) -> None:
        """The post-stroke hold and, unless the next unit takes over, the retraction."""
        if unit.family == "still":
            if unit.peaks_s:
                unit.start_s = max(unit.phrase_start_s, unit.peaks_s[0] - 0.3)
                unit.end_s = min(unit.phrase_end_s, unit.peaks_s[-1] + 0.3)
            else:
                unit.start_s, unit.end_s = unit.phrase_start_s, unit.phrase_end_s
            return
        last_apex = unit.apex_s[-1]
        last_in_phrase = next_unit is None or next_unit.phrase_start_s != unit.phrase_start_s
        hold_end = max(unit.phrase_end_s if last_in_phrase else last_apex + 0.3, last_apex + 0.3)
        if last_in_phrase and self.rng.random() < P_LONG_HOLD:
            hold_end += float(self.rng.uniform(0.3, 0.8))
        else:
            hold_end += float(self.rng.uniform(0.0, 0.25))
        shared = next_unit is not None and bool(set(unit.tracks) & set(next_unit.tracks))
        if shared and next_unit.peaks_s:
            # Leave the next unit time to prepare and strike its first peak.
            hold_end = min(hold_end, next_unit.peaks_s[0] - 0.45)
        hold_end = max(hold_end, max(self.tracks[n].free_from_s() for n in unit.tracks))
        hold_start = max(self.tracks[n].last_time_s for n in unit.tracks)
        drift = self.rng.normal(0.0, 1.0, size=7)
        for n in unit.tracks:
            value = self.tracks[n].last_value
            if n in ("L", "R"):
                value = value + drift
            self.tracks[n].add(hold_end, value)
        unit.phases.append(("hold", hold_start, hold_end))
        takes_over = (
            shared
            and bool(next_unit.peaks_s)
            and next_unit.peaks_s[0] - hold_end < COARTICULATION_GAP_S + 0.5
        )
        end = hold_end
        retract_s = float(self.rng.uniform(0.45, 0.75))
        for n in unit.tracks:
            if takes_over and n in next_unit.tracks:
                self.away_from_rest.add(n)
                continue
            self.away_from_rest.discard(n)
            end = self.tracks[n].add(hold_end + retract_s, self.rest[n])
        if end > hold_end:
            unit.phases.append(("retraction", hold_end, end))
        unit.end_s = end


def _arm_delta(raise_: float = 0.0, **values: float) -> np.ndarray:
    out = np.zeros(len(poses.ARM_PARAMS))
    out[poses.ARM_PARAMS.index("raise")] = raise_
    for k, v in values.items():
        out[poses.ARM_PARAMS.index(k)] = v
    return out


def idle_motion(times_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Additive idle motion (frames, PARAM_COUNT) in degrees: breathing and slow sway."""
    out = np.zeros((len(times_s), poses.PARAM_COUNT))
    breath_period_s = float(rng.uniform(3.5, 5.0))
    phase = float(rng.uniform(0, 2 * np.pi))
    out[:, poses.PARAM_INDEX["spine_lean"]] += 0.4 * np.sin(
        2 * np.pi * times_s / breath_period_s + phase
    )
    amplitudes_deg = {
        "spine_lean": 0.4,
        "spine_twist": 0.6,
        "spine_side": 0.5,
        "head_pitch": 1.0,
        "head_yaw": 1.2,
        "head_roll": 0.6,
        "L_raise": 0.6,
        "L_front": 0.8,
        "L_elbow": 1.0,
        "L_shrug": 0.3,
        "R_shrug": 0.3,
        "R_raise": 0.6,
        "R_front": 0.8,
        "R_elbow": 1.0,
    }
    for name, amp in amplitudes_deg.items():
        periods = rng.uniform(2.5, 9.0, size=3)
        phases = rng.uniform(0, 2 * np.pi, size=3)
        wave = np.sin(2 * np.pi * times_s[:, None] / periods + phases).sum(axis=1) / np.sqrt(3)
        out[:, poses.PARAM_INDEX[name]] += amp * wave
    return out


def generate(
    features: np.ndarray,
    rng: np.random.Generator,
    fps: float = FPS,
    frames: int | None = None,
) -> SynthMotion:
    """Gesture motion for an utterance with (frames, 3) 20 fps model features.

    The motion has `frames` frames at `fps` (default: the duration of the features).
    """
    prosody = analyse(features)
    expressivity = float(rng.uniform(0.75, 1.15))
    units = plan_units(prosody, rng)
    planner = _Planner(rng, expressivity)
    done: list[GestureUnit] = []
    for i, unit in enumerate(units):
        if unit.family != "still":
            planner.plan_apexes(unit)
            if not unit.planned_apex_s:  # the body is still busy with the previous gesture
                continue
        done.append(unit)
        planner.retract_leftovers(keep=unit.tracks)
        if unit.family != "still":
            getattr(planner, unit.family)(unit)
        planner.finish(unit, units[i + 1] if i + 1 < len(units) else None)
    planner.retract_leftovers()
    duration_s = len(features) / FPS
    frames = int(np.floor(duration_s * fps)) if frames is None else frames
    times_s = np.arange(frames) / fps
    params = np.zeros((frames, poses.PARAM_COUNT))
    for name, dims in TRACK_DIMS.items():
        params[:, list(dims)] = planner.tracks[name].evaluate(times_s)
    params += idle_motion(times_s, rng)
    return SynthMotion(
        rotvecs=poses.params_to_rotvecs(params),
        params=params,
        fps=fps,
        units=done,
        prosody=prosody,
        expressivity=expressivity,
    )
