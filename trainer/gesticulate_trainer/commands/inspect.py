"""`gesticulate-train inspect`: look at motion: pictures and statistics of a BVH or a corpus.

For a BVH file: prints its frame rate, length and joints; if it carries the 12 model joints,
the motion statistics of `motion_stats` against its speech (the paired `audio<ID>.wav` /
`<name>.wav` next to it, or --wav), and the gesture units of its labels file if there is one.
--strip writes a stick-figure image strip (front and side view), --gif an animation and
--timeline a plot of speech power, effector speed, prosodic peaks, apexes and labelled units.
Pictures show the file's own skeleton, or with --as-model the 12 model joints on the Takeuchi
skeleton as `prepare` reads them (joint aliases, folded intermediate joints, facing). Any BVH
works for the pictures (e.g. a CMU clip); statistics need the model joints.

For a corpus folder: the pooled statistics of every pair in it and the gesture units per
family (from the labels), optionally saved as JSON with --json.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from gesticulate_trainer import bvh, kinematics, motion_stats, resample, skeleton
from gesticulate_trainer.features import FeatureExtractionError, model_features
from gesticulate_trainer.prepare import PrepareError, _partner_wav, find_pairs


class InspectError(ValueError):
    """Bad input to `inspect`; the message names the file."""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "inspect",
        help="stick-figure pictures and motion statistics of a BVH file or corpus folder",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("path", type=Path, help="a BVH file or a folder of BVH + WAV pairs")
    parser.add_argument("--wav", type=Path, help="speech for a BVH file (default: its pair)")
    parser.add_argument("--strip", type=Path, help="write a stick-figure strip (PNG)")
    parser.add_argument("--gif", type=Path, help="write an animated GIF")
    parser.add_argument("--timeline", type=Path, help="write a speech/motion timeline (PNG)")
    parser.add_argument("--start", type=float, default=0.0, help="first second to draw")
    parser.add_argument("--seconds", type=float, default=8.0, help="seconds to draw (default 8)")
    parser.add_argument("--frames", type=int, default=12, help="frames in the strip (default 12)")
    parser.add_argument("--json", type=Path, help="save the statistics as JSON")
    parser.add_argument(
        "--as-model",
        action="store_true",
        help="draw the motion as the model sees it (12 joints on the Takeuchi skeleton) "
        "instead of the file's own skeleton",
    )
    parser.add_argument(
        "--families", type=Path, help="(folder) write one example of each gesture family (PNG)"
    )
    parser.set_defaults(func=run)


def _window(args: argparse.Namespace, frames: int, fps: float) -> tuple[int, int]:
    start = max(0, int(round(args.start * fps)))
    end = min(frames, start + int(round(args.seconds * fps)))
    if end - start < 2:
        raise InspectError(f"{args.path}: --start {args.start} s is past the end of the motion")
    return start, end


def _labels_of(path: Path) -> dict | None:
    labels = path.with_suffix(".json")
    if labels.is_file():
        try:
            return json.loads(labels.read_text())
        except ValueError:
            return None
    return None


def inspect_file(args: argparse.Namespace) -> dict:
    clip = bvh.read_bvh(args.path)
    print(
        f"{args.path}: {clip.frame_count} frames at {clip.fps:.2f} fps "
        f"({clip.frame_count / clip.fps:.2f} s), {len(clip.joints)} joints"
    )
    try:
        rotvecs = resample.resample_rotvecs(bvh.model_rotvecs(clip), clip.fps, skeleton.FPS)
    except bvh.BvhError as error:
        rotvecs = None
        print(f"  no model statistics: {error}")
    if rotvecs is not None and args.as_model:
        points, bones, fps, faces_minus_z = (
            kinematics.model_points_cm(rotvecs),
            kinematics.model_bones(),
            float(skeleton.FPS),
            True,
        )
        trail: tuple[int, ...] = (kinematics.LEFT_HAND_TIP, kinematics.RIGHT_HAND_TIP)
    else:
        points, bones = kinematics.bvh_points_cm(clip)
        fps, trail = clip.fps, ()
        faces_minus_z = rotvecs is not None and not bvh.faces_plus_z(clip)
    report: dict = {"file": str(args.path), "frames": clip.frame_count, "fps": clip.fps}
    features = measures = None
    labels = _labels_of(args.path)
    wav = args.wav or _partner_wav(args.path)[1]
    if rotvecs is not None and wav.is_file():
        try:
            features = model_features(wav)
        except FeatureExtractionError as error:
            raise InspectError(str(error)) from None
        measures = motion_stats.frame_measures(rotvecs, features)
        stats = motion_stats.summarise([measures])
        print(f"  speech: {wav}")
        for line in stats.lines():
            print(f"  {line}")
        report["stats"] = stats.to_json()
    elif rotvecs is not None:
        print(f"  no speech found ({wav} is absent; give --wav for speech statistics)")
    if labels is not None:
        counts = Counter(u["family"] for u in labels.get("units", []))
        print("  gesture units: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        report["units_per_family"] = dict(counts)
    start, end = _window(args, len(points), fps)
    if args.strip:
        frames = np.linspace(start, end - 1, args.frames).round().astype(int).tolist()
        from gesticulate_trainer import render

        render.stick_strip(
            points, bones, frames, args.strip, fps, faces_minus_z, trail, title=args.path.name
        )
        print(f"  wrote {args.strip}")
    if args.gif:
        from gesticulate_trainer import render

        render.stick_gif(points, bones, args.gif, fps, faces_minus_z, start, end)
        print(f"  wrote {args.gif}")
    if args.timeline:
        if measures is None or features is None:
            raise InspectError(f"{args.path}: --timeline needs the model joints and speech")
        from gesticulate_trainer import render
        from gesticulate_trainer.synth.prosody import analyse

        n = min(len(measures.speed_cm_s), len(features))
        a, b = min(start, n - 2), min(end, n)
        prosody = analyse(features[:n])
        peaks = prosody.peaks[(prosody.peaks >= a) & (prosody.peaks < b)] - a
        apexes = motion_stats.apex_frames(measures.speed_cm_s[:n])
        apexes = apexes[(apexes >= a) & (apexes < b)] - a
        units = [
            {
                **u,
                "start_s": u["start_s"] - a / skeleton.FPS,
                "end_s": u["end_s"] - a / skeleton.FPS,
            }
            for u in (labels or {}).get("units", [])
            if u["end_s"] > a / skeleton.FPS and u["start_s"] < b / skeleton.FPS
        ]
        render.timeline(
            args.timeline,
            measures.speed_cm_s[a:b],
            features[a:b],
            prosody.speech[a:b],
            peaks,
            apexes,
            units,
            title=f"{args.path.name} from {a / skeleton.FPS:.1f} s",
        )
        print(f"  wrote {args.timeline}")
    return report


def inspect_folder(args: argparse.Namespace) -> dict:
    try:
        pairs = find_pairs(args.path)
    except PrepareError as error:
        raise InspectError(str(error)) from None
    all_measures = []
    examples: dict[str, tuple[str, np.ndarray, list[int], int]] = {}
    families: Counter[str] = Counter()
    variants: Counter[str] = Counter()
    offsets_s: list[float] = []
    from tqdm import tqdm

    for pair in tqdm(pairs, desc="inspect", unit="file"):
        clip = bvh.read_bvh(pair.bvh)
        rotvecs = resample.resample_rotvecs(bvh.model_rotvecs(clip), clip.fps, skeleton.FPS)
        try:
            features = model_features(pair.wav)
        except FeatureExtractionError as error:
            raise InspectError(str(error)) from None
        all_measures.append(motion_stats.frame_measures(rotvecs, features))
        labels = _labels_of(pair.bvh)
        for unit in (labels or {}).get("units", []):
            if args.families and unit["family"] not in examples and unit["apex_s"]:
                examples[unit["family"]] = _example(unit, rotvecs)
            families[unit["family"]] += 1
            variants[f"{unit['family']}:{unit['variant']}"] += 1
            peaks = unit.get("stroke_peaks_s", [])
            offsets_s += [a - p for a, p in zip(unit["apex_s"], peaks, strict=True)]
    stats = motion_stats.summarise(all_measures)
    print(f"{args.path}: {len(pairs)} pairs, {stats.frames / skeleton.FPS / 60:.1f} minutes")
    for line in stats.lines():
        print(f"  {line}")
    report: dict = {"folder": str(args.path), "pairs": len(pairs), "stats": stats.to_json()}
    if families:
        total = sum(families.values())
        print("  gesture units per family (labels):")
        for family, count in sorted(families.items()):
            print(f"    {family:8s} {count:6d}  {100 * count / total:5.1f}%")
        off = np.array(offsets_s)
        if off.size:
            print(
                f"  labelled apex - peak: mean {1000 * off.mean():.0f} ms, "
                f"sd {1000 * off.std():.0f} ms, range [{1000 * off.min():.0f}, "
                f"{1000 * off.max():.0f}] ms over {off.size} strokes"
            )
        report["units_per_family"] = dict(families)
        report["units_per_variant"] = dict(variants)
    if args.families:
        if not examples:
            raise InspectError(f"{args.path}: no labelled gesture units to draw")
        from gesticulate_trainer import render

        order = [f for f in render.FAMILY_COLOURS if f in examples]
        render.family_sheet(
            [examples[f] for f in order],
            kinematics.model_bones(),
            args.families,
            (kinematics.LEFT_HAND_TIP, kinematics.RIGHT_HAND_TIP),
        )
        print(f"  wrote {args.families}")
    return report


def _example(unit: dict, rotvecs: np.ndarray) -> tuple[str, np.ndarray, list[int], int]:
    """A unit to draw: its label, the file's points, 6 frames over the unit and its apex."""
    fps = skeleton.FPS
    start = int(unit["start_s"] * fps)
    end = min(int(unit["end_s"] * fps), len(rotvecs) - 1)
    apex = min(int(round(unit["apex_s"][0] * fps)), end)
    frames = sorted({*np.linspace(start, end, 5).round().astype(int).tolist(), apex})
    label = f"{unit['family']} {unit['variant']}".strip()
    return label, kinematics.model_points_cm(rotvecs), frames, apex


def run(args: argparse.Namespace) -> int:
    try:
        if args.path.is_dir():
            report = inspect_folder(args)
        elif args.path.is_file():
            report = inspect_file(args)
        else:
            raise InspectError(f"{args.path}: no such file or folder")
    except (InspectError, bvh.BvhError) as error:
        print(f"gesticulate-train: {error}", file=sys.stderr)
        return 1
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    return 0
