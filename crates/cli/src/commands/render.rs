//! `gesticulate render`: pictures of the avatar in a pose or moving through a BVH clip, drawn
//! headless (any wgpu adapter; Mesa's lavapipe in CI) and written as PNG.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use avatar::headless::{Image, OffscreenAvatar};
use avatar::pose::{self, JointRotations, NamedPose};
use avatar::{Avatar, Retarget};
use clap::Args;
use gesture_model::bvh;
use gpu_device::{headless_device, DeviceOptions, HeadlessDevice};

/// Render the avatar to PNG: a named pose, or a BVH clip as frames, one moment or a contact
/// sheet.
///
/// Motion comes from a WAV file (speech: the generator makes gestures for it with `--seed`, as
/// `gesticulate synth` does) or a BVH file of any skeleton (the model's 12 joints are found by
/// name, e.g. Takeuchi, CMU or Mixamo names), and is slerped between its frames. With no INPUT
/// the `--pose` is drawn. The avatar is the bundled mannequin unless `--avatar` names a skinned
/// glTF file; its bones are found by name (Mixamo, Quaternius, GENEA, VRM, Unreal), or by a
/// `--mapping` file of `ModelJoint = bone name` lines.
///
/// Output: with `--time T`, a named pose or `--contact-sheet N`, one PNG at `--out`; otherwise
/// a folder of frames `frame_00000.png`, ... at `--fps`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Speech (`.wav`) to gesture to, or a BVH motion file. Without it, `--pose` is rendered.
    pub input: Option<PathBuf>,
    /// Noise seed for speech input: each seed is a different, equally plausible gesture.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Model manifest for speech input; default: the bundled model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Named pose drawn when there is no INPUT: rest (the rest pose of silence, arms hanging at
    /// the sides), t-pose (the skeleton's own rest, every rotation zero, arms stretched
    /// sideways), arms-up or gesture.
    #[arg(long, default_value = "rest")]
    pub pose: String,
    /// Avatar (.glb or .gltf with a skin); default: the bundled mannequin.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Bone mapping file (`ModelJoint = avatar bone`, one a line, `#` comments) overriding the
    /// name map.
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Picture size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Draw one moment, T seconds into the motion, as a single PNG.
    #[arg(long, value_name = "T")]
    pub time: Option<f32>,
    /// Frames per second of a frame sequence.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f32,
    /// One PNG with a grid of N moments spread evenly over the clip (with no INPUT: the named
    /// poses side by side).
    #[arg(long, value_name = "N")]
    pub contact_sheet: Option<usize>,
    /// Columns of the contact sheet.
    #[arg(long, default_value_t = 4)]
    pub columns: usize,
    /// Output PNG file, or the folder for a frame sequence.
    #[arg(long, short)]
    pub out: PathBuf,
}

/// Largest side of a picture, and most frames of a sequence or sheet.
const MAX_SIDE_PX: u32 = 8192;
const MAX_FRAMES: usize = 100_000;

fn parse_size(text: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, found {text:?}"))?;
    let parse = |s: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| format!("{s:?} is not a whole number of pixels"))
    };
    let (w, h) = (parse(w)?, parse(h)?);
    if !(16..=MAX_SIDE_PX).contains(&w) || !(16..=MAX_SIDE_PX).contains(&h) {
        return Err(format!(
            "size {w}x{h} outside 16..{MAX_SIDE_PX} pixels a side"
        ));
    }
    Ok((w, h))
}

/// Motion to draw: frames of 36-D poses at `fps`.
struct Clip {
    frames: Vec<[f32; gesture_model::skeleton::POSE_DIM]>,
    fps: f32,
}

impl Clip {
    fn duration_s(&self) -> f32 {
        (self.frames.len().saturating_sub(1)) as f32 / self.fps
    }

    fn at(&self, t_s: f32) -> JointRotations {
        pose::sample(&self.frames, self.fps, t_s)
    }
}

fn load_avatar(args: &RenderArgs) -> Result<(Avatar, Retarget)> {
    let (avatar, retarget, _) =
        avatar_and_retarget(args.avatar.as_deref(), args.mapping.as_deref())?;
    Ok((avatar, retarget))
}

/// The avatar file at `avatar` (or the bundled mannequin), retargeted by bone names or by the
/// mapping file at `mapping`; with the file's bytes when it is a glTF binary.
pub fn avatar_and_retarget(
    avatar: Option<&Path>,
    mapping: Option<&Path>,
) -> Result<(Avatar, Retarget, Option<Vec<u8>>)> {
    let (avatar, bytes) = match avatar {
        Some(path) => {
            let loaded = avatar::load_file(path)
                .with_context(|| format!("loading avatar {}", path.display()))?;
            let bytes = std::fs::read(path).ok().filter(|b| b.starts_with(b"glTF"));
            (loaded, bytes)
        }
        None => (
            avatar::load_glb(avatar::MANNEQUIN_GLB).context("loading the bundled mannequin")?,
            Some(avatar::MANNEQUIN_GLB.to_vec()),
        ),
    };
    for warning in &avatar.warnings {
        eprintln!("gesticulate: avatar: {warning}");
    }
    let mapping = match mapping {
        Some(path) => Some(
            std::fs::read_to_string(path)
                .with_context(|| format!("reading mapping file {}", path.display()))?,
        ),
        None => None,
    };
    let retarget = Retarget::new(&avatar, mapping.as_deref()).context("retargeting the avatar")?;
    eprintln!(
        "gesticulate: bones ({}): {}",
        retarget.summary(),
        retarget.describe(&avatar)
    );
    Ok((avatar, retarget, bytes))
}

fn write_png(path: &Path, image: &Image) -> Result<()> {
    super::write_output(&path.to_string_lossy(), &image.to_png())
}

pub fn run(args: &RenderArgs) -> Result<()> {
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps must be a positive number, not {}", args.fps);
    }
    let named = NamedPose::from_name(&args.pose).with_context(|| {
        let names: Vec<&str> = NamedPose::ALL.iter().map(|p| p.name()).collect();
        format!("unknown pose {:?} (one of {})", args.pose, names.join(", "))
    })?;
    // One device for the generator and the renderer.
    let gpu =
        headless_device(DeviceOptions::default()).context("setting up the GPU for rendering")?;
    let clip = match &args.input {
        Some(path) if is_wav(path) => Some(speech_clip(path, args, &gpu)?),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let motion =
                bvh::read_motion(&text).with_context(|| format!("reading {}", path.display()))?;
            Some(Clip {
                frames: motion.frames,
                fps: motion.fps,
            })
        }
        None => None,
    };

    let (avatar, retarget) = load_avatar(args)?;
    let (device, queue) = (&gpu.device, &gpu.queue);
    eprintln!(
        "gesticulate: rendering on {} ({:?})",
        gpu.info.name, gpu.info.backend
    );
    let (w, h) = args.size;
    let mut off = OffscreenAvatar::new(device, queue, avatar, retarget, w, h)
        .context("preparing the avatar for the GPU")?;
    let mut draw = |rotations: &JointRotations| {
        off.render(device, queue, rotations)
            .context("rendering a frame")
    };

    match (clip, args.time, args.contact_sheet) {
        (None, _, Some(_)) => {
            let frames = NamedPose::ALL
                .iter()
                .map(|p| draw(&p.rotations()))
                .collect::<Result<Vec<_>>>()?;
            sheet(&args.out, &frames, args.columns)
        }
        (None, _, None) => write_png(&args.out, &draw(&named.rotations())?),
        (Some(clip), Some(t), _) => {
            if !t.is_finite() || t < 0.0 {
                bail!("--time must be a non-negative number of seconds, not {t}");
            }
            if t > clip.duration_s() {
                eprintln!(
                    "gesticulate: --time {t} s is past the clip's end ({:.2} s); showing its last frame",
                    clip.duration_s()
                );
            }
            write_png(&args.out, &draw(&clip.at(t))?)
        }
        (Some(clip), None, Some(n)) => {
            if n == 0 || n > MAX_FRAMES {
                bail!("--contact-sheet needs 1..{MAX_FRAMES} frames, not {n}");
            }
            let step = if n > 1 {
                clip.duration_s() / (n - 1) as f32
            } else {
                0.0
            };
            let frames = (0..n)
                .map(|i| draw(&clip.at(i as f32 * step)))
                .collect::<Result<Vec<_>>>()?;
            sheet(&args.out, &frames, args.columns)
        }
        (Some(clip), None, None) => {
            let count = (clip.duration_s() * args.fps).floor() as usize + 1;
            if count > MAX_FRAMES {
                bail!("{count} frames is too many; lower --fps or use --time");
            }
            std::fs::create_dir_all(&args.out)
                .with_context(|| format!("creating {}", args.out.display()))?;
            for i in 0..count {
                let image = draw(&clip.at(i as f32 / args.fps))?;
                write_png(&args.out.join(format!("frame_{i:05}.png")), &image)?;
            }
            eprintln!(
                "gesticulate: wrote {count} frames to {}",
                args.out.display()
            );
            Ok(())
        }
    }
}

fn is_wav(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("wav"))
}

/// Gestures for speech: the generator's motion for `path` with `--seed` (smoothed like
/// `gesticulate synth`'s default).
fn speech_clip(path: &Path, args: &RenderArgs, gpu: &HeadlessDevice) -> Result<Clip> {
    use gesture_model::synth::{synthesize, Smoothing};
    let model = super::synth::load_model(args.model.as_deref())?;
    let features = super::synth::wav_features(path)?;
    let (mut generator, backend) =
        super::synth::generator(&model, super::synth::GeneratorChoice::Auto, 1, Some(gpu))?;
    let smoothing = Smoothing::ZeroPhase {
        cutoff_hz: gesture_model::filter::DEFAULT_CUTOFF_HZ,
    };
    let mut motions = synthesize(
        &model.manifest,
        generator.as_mut(),
        &features,
        &[args.seed],
        smoothing,
    )
    .context("generating motion")?;
    let frames = motions.pop().unwrap_or_default();
    eprintln!(
        "gesticulate: {} frames of motion for {} (seed {}) on the {backend}",
        frames.len(),
        path.display(),
        args.seed
    );
    Ok(Clip {
        frames,
        fps: gesture_model::MOTION_FPS as f32,
    })
}

fn sheet(out: &Path, frames: &[Image], columns: usize) -> Result<()> {
    let image = Image::contact_sheet(frames, columns).context("no frames for the contact sheet")?;
    write_png(out, &image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_size("640x360"), Ok((640, 360)));
        assert_eq!(parse_size("32X48"), Ok((32, 48)));
        for bad in ["640", "0x10", "10x99999", "ax3", "-1x20"] {
            assert!(parse_size(bad).is_err(), "{bad} accepted");
        }
    }

    fn args(input: Option<PathBuf>, out: PathBuf) -> RenderArgs {
        RenderArgs {
            input,
            seed: 0,
            model: None,
            pose: "arms-up".to_string(),
            avatar: None,
            mapping: None,
            size: (96, 64),
            time: None,
            fps: 20.0,
            contact_sheet: None,
            columns: 2,
            out,
        }
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let image = Image::read_png(path).unwrap_or_else(|e| panic!("{e}"));
        (image.width, image.height)
    }

    /// Whether a GPU adapter is there (test-support skips without one, or fails under
    /// `GESTICULATE_REQUIRE_GPU=1`).
    fn have_gpu() -> bool {
        test_support::gpu_device().is_some()
    }

    /// Renders a pose, a BVH moment, a contact sheet and a frame sequence (skips without a
    /// GPU adapter; set WGPU_BACKEND=vulkan for lavapipe).
    #[test]
    fn renders_poses_bvh_moments_sheets_and_frames() {
        if !have_gpu() {
            return;
        }
        let dir = std::env::temp_dir().join(format!("gesticulate-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let bvh_path = dir.join("wave.bvh");
        let mut frames = vec![[0.0f32; gesture_model::skeleton::POSE_DIM]; 11];
        for (i, f) in frames.iter_mut().enumerate() {
            f[3 * 9 + 2] = 0.1 * i as f32; // RightArm about Z: the arm rises
        }
        std::fs::write(&bvh_path, bvh::write_motion(&frames, 20.0))
            .unwrap_or_else(|e| panic!("{e}"));

        let pose_png = dir.join("pose.png");
        run(&args(None, pose_png.clone())).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(png_size(&pose_png), (96, 64));

        let moment = dir.join("moment.png");
        let mut a = args(Some(bvh_path.clone()), moment.clone());
        a.time = Some(0.25);
        run(&a).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(png_size(&moment), (96, 64));

        let sheet_png = dir.join("sheet.png");
        let mut a = args(Some(bvh_path.clone()), sheet_png.clone());
        a.contact_sheet = Some(4);
        run(&a).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(png_size(&sheet_png), (2 * 96 + 2, 2 * 64 + 2));

        let seq = dir.join("frames");
        let mut a = args(Some(bvh_path), seq.clone());
        a.fps = 10.0;
        run(&a).unwrap_or_else(|e| panic!("{e:#}"));
        // 0.5 s of motion at 10 fps: frames at 0, 0.1, ..., 0.5 s.
        assert!(seq.join("frame_00005.png").is_file() && !seq.join("frame_00006.png").exists());
        assert_ne!(
            std::fs::read(seq.join("frame_00000.png")).ok(),
            std::fs::read(seq.join("frame_00005.png")).ok(),
            "the arm moved, so the first and last frames differ"
        );

        // `rest` is the arms-down rest pose, not the T-pose.
        let mut named = Vec::new();
        for name in ["rest", "t-pose"] {
            let out = dir.join(format!("{name}.png"));
            let mut a = args(None, out.clone());
            a.pose = name.to_string();
            run(&a).unwrap_or_else(|e| panic!("{e:#}"));
            named.push(Image::read_png(&out).unwrap_or_else(|e| panic!("{e}")));
        }
        assert_ne!(named[0], named[1], "rest and t-pose drew the same picture");

        let mut bad = args(None, dir.join("x.png"));
        bad.pose = "cartwheel".to_string();
        assert!(run(&bad).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Speech input runs the generator: different seeds give different pictures.
    #[test]
    fn renders_speech_with_a_seed() {
        let Some(wav) = test_support::shared_asset("speech/arctic_a0009.wav") else {
            return;
        };
        if !have_gpu() {
            return;
        }
        let dir =
            std::env::temp_dir().join(format!("gesticulate-render-wav-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let mut pictures = Vec::new();
        for seed in [1, 2] {
            let out = dir.join(format!("seed{seed}.png"));
            let mut a = args(Some(wav.clone()), out.clone());
            a.seed = seed;
            a.time = Some(1.5);
            run(&a).unwrap_or_else(|e| panic!("{e:#}"));
            pictures.push(std::fs::read(&out).unwrap_or_default());
        }
        assert!(!pictures[0].is_empty());
        assert_ne!(pictures[0], pictures[1], "two seeds drew the same gesture");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
