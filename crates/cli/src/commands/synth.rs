//! `gesticulate synth`: speech in, motion out (CSV, JSON or BVH).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use gesture_gpu::{GpuError, GpuGenerator};
use gesture_model::filter::DEFAULT_CUTOFF_HZ;
use gesture_model::skeleton::MODEL_JOINTS;
use gesture_model::synth::{synthesize, Pose, PostProcess, Smoothing};
use gesture_model::{ChunkGenerator, CpuGenerator, FastGenerator, Model, MOTION_FPS};
use gpu_device::{headless_device, DeviceOptions, HeadlessDevice};
use prosody::ProsodyConfig;

/// Longest input accepted, in seconds.
const MAX_INPUT_S: f64 = 3600.0;

/// Generate gestures for a WAV file.
///
/// Extracts prosody, runs the generator chunk by chunk (on the GPU when an adapter is found,
/// else on the fast CPU generator) and writes 20 fps motion: `.csv` (time and 36 rotation-vector
/// columns, radians), `.json` or `.bvh` (Takeuchi skeleton), chosen by the extension of
/// `--out`. The same seed always gives the same motion.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Input WAV file.
    pub input: PathBuf,
    /// Output file: `.csv`, `.json`, `.bvh`, or `.glb` (the avatar with the motion as an
    /// animation clip).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Noise seed: each seed is a different, equally plausible gesture.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Model manifest (`<name>.json` next to `<name>.safetensors`); default: the bundled model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Use the fast CPU generator even when a GPU adapter exists.
    #[arg(long)]
    pub cpu: bool,
    /// Use the CPU reference generator (clarity first, several times slower; for checks).
    #[arg(long)]
    pub reference: bool,
    /// Cut-off of the zero-phase low-pass in Hz; 0 disables smoothing.
    #[arg(long, default_value_t = DEFAULT_CUTOFF_HZ)]
    pub cutoff_hz: f32,
    /// Avatar for `.glb` output (a `.glb` or `.vrm` file); default: the bundled mannequin.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Bone mapping file for `--avatar` (as for `render --mapping`).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Gesture energy: each joint's rotation scaled away from the rest pose (0 = rest pose,
    /// 1 = the model's motion, up to 2; the page's slider spans 0.25-1.5).
    #[arg(long, default_value_t = gesture_model::energy::DEFAULT_ENERGY)]
    pub energy: f32,
}

/// Output formats, by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Csv,
    Json,
    Bvh,
    /// The avatar with the motion as an animation clip.
    Glb,
}

fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("csv") => Ok(Format::Csv),
        Some("json") => Ok(Format::Json),
        Some("bvh") => Ok(Format::Bvh),
        Some("glb") => Ok(Format::Glb),
        _ => bail!(
            "--out {}: the extension must be .csv, .json, .bvh or .glb",
            path.display()
        ),
    }
}

/// The model named by `--model`, or the bundled one.
pub fn load_model(path: Option<&Path>) -> Result<Model> {
    match path {
        Some(p) => Model::load(p).with_context(|| format!("loading model {}", p.display())),
        None => Model::bundled().context("loading the bundled model"),
    }
}

/// Which generator a command runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeneratorChoice {
    /// The GPU generator when an adapter exists, else the fast CPU generator.
    Auto,
    /// The fast CPU generator.
    Cpu,
    /// The CPU reference (clarity first, slow): for checks.
    Reference,
}

impl GeneratorChoice {
    /// From the `--cpu` and `--reference` flags.
    pub fn from_flags(cpu: bool, reference: bool) -> Self {
        match (cpu, reference) {
            (_, true) => Self::Reference,
            (true, false) => Self::Cpu,
            (false, false) => Self::Auto,
        }
    }
}

/// The generator `choice` names (see [`GeneratorChoice`]), with a description for reports.
/// `Auto` runs the GPU generator on `device` when given (a caller that renders too opens one
/// device for both), else on a headless device of its own.
pub fn generator(
    model: &Model,
    choice: GeneratorChoice,
    max_batch: usize,
    device: Option<&HeadlessDevice>,
) -> Result<(Box<dyn ChunkGenerator>, String)> {
    let fast = || -> Result<(Box<dyn ChunkGenerator>, String)> {
        let generator = FastGenerator::new(&model.weights, max_batch)?;
        let name = format!("fast CPU generator ({})", generator.backend().name());
        Ok((Box::new(generator), name))
    };
    match choice {
        GeneratorChoice::Reference => {
            return Ok((
                Box::new(CpuGenerator::new(model.weights.clone())),
                "CPU reference".into(),
            ))
        }
        GeneratorChoice::Cpu => return fast(),
        GeneratorChoice::Auto => {}
    }
    let on = |d: &HeadlessDevice| {
        GpuGenerator::new(&d.device, &d.queue, &model.weights, max_batch)
            .map(|generator| (generator, d.info.name.clone()))
    };
    let gpu = match device {
        Some(d) => on(d),
        None => headless_device(DeviceOptions::default())
            .map_err(GpuError::from)
            .and_then(|d| on(&d)),
    };
    match gpu {
        Ok((generator, name)) => Ok((Box::new(generator), format!("GPU ({name})"))),
        Err(error) => {
            eprintln!("gesticulate: {error}; falling back to the fast CPU generator");
            fast()
        }
    }
}

/// Model features (`[power_db, f0_semitone, voiced_fraction]` at 20 fps) of a WAV file.
pub fn wav_features(path: &Path) -> Result<Vec<[f32; 3]>> {
    let audio = prosody::wav::read_mono(path, MAX_INPUT_S)
        .with_context(|| format!("reading {}", path.display()))?;
    let frames = prosody::extract_model_frames(
        &audio.samples,
        audio.sample_rate_hz,
        &ProsodyConfig::default(),
    )
    .with_context(|| format!("analysing {}", path.display()))?;
    Ok(frames.iter().map(|f| f.to_array()).collect())
}

pub fn run(args: &SynthArgs) -> Result<()> {
    let format = format_of(&args.out)?;
    if !(args.cutoff_hz.is_finite() && (0.0..10.0).contains(&args.cutoff_hz)) {
        bail!("--cutoff-hz must be in 0 ..< 10 (the Nyquist frequency at 20 fps)");
    }
    let energy = gesture_model::energy::check_energy(args.energy)
        .map_err(|e| anyhow::anyhow!("--energy: {e}"))?;
    // The avatar first, so that a bad one is reported before the generation.
    let avatar = if format == Format::Glb {
        let (avatar, retarget, bytes) =
            super::render::avatar_and_retarget(args.avatar.as_deref(), args.mapping.as_deref())?;
        let bytes = bytes.context(
            "--avatar: .glb output needs a glTF binary avatar (.glb or .vrm), not a .gltf",
        )?;
        Some((avatar, retarget, bytes))
    } else {
        if args.avatar.is_some() || args.mapping.is_some() {
            eprintln!("gesticulate: --avatar and --mapping only matter for .glb output");
        }
        None
    };
    let model = load_model(args.model.as_deref())?;
    let features = wav_features(&args.input)?;
    let (mut generator, backend) = generator(
        &model,
        GeneratorChoice::from_flags(args.cpu, args.reference),
        1,
        None,
    )?;
    let smoothing = if args.cutoff_hz > 0.0 {
        Smoothing::ZeroPhase {
            cutoff_hz: args.cutoff_hz,
        }
    } else {
        Smoothing::None
    };
    let start = std::time::Instant::now();
    let mut motions = synthesize(
        &model.manifest,
        generator.as_mut(),
        &features,
        &[args.seed],
        PostProcess { energy, smoothing },
    )
    .context("generating motion")?;
    let motion = motions.pop().unwrap_or_default();
    let elapsed_s = start.elapsed().as_secs_f64();
    let bytes = match (format, avatar) {
        (Format::Csv, _) => to_csv(&motion).into_bytes(),
        (Format::Json, _) => to_json(&motion, args.seed, &model)?.into_bytes(),
        (Format::Bvh, _) => gesture_model::bvh::write_motion(&motion, 20.0).into_bytes(),
        (Format::Glb, Some((avatar, retarget, glb))) => {
            let clip = format!("{} seed {}", stem(&args.input), args.seed);
            avatar::export::animated_glb(
                &glb,
                &avatar,
                &retarget,
                &motion,
                MOTION_FPS as f32,
                &clip,
            )
            .context("writing the animated glTF")?
        }
        (Format::Glb, None) => bail!("no avatar for .glb output"),
    };
    super::write_output(&args.out.to_string_lossy(), &bytes)?;
    eprintln!(
        "{}: {} frames ({:.2} s) with seed {} on the {backend} in {elapsed_s:.3} s",
        args.out.display(),
        motion.len(),
        motion.len() as f64 / 20.0,
        args.seed
    );
    Ok(())
}

/// The file name of `path` without its extension (for the clip's name).
fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(|| "take".to_string(), |s| s.to_string_lossy().into_owned())
}

/// Column names of the CSV output after `time_s`.
pub fn csv_columns() -> Vec<String> {
    MODEL_JOINTS
        .iter()
        .flat_map(|j| ["x", "y", "z"].map(|axis| format!("{j}_{axis}")))
        .collect()
}

fn to_csv(motion: &[Pose]) -> String {
    let mut text = format!("time_s,{}\n", csv_columns().join(","));
    for (i, pose) in motion.iter().enumerate() {
        text.push_str(&format!("{:.2}", i as f64 / 20.0));
        for v in pose {
            text.push_str(&format!(",{v:.6}"));
        }
        text.push('\n');
    }
    text
}

fn to_json(motion: &[Pose], seed: u64, model: &Model) -> Result<String> {
    // serde serialises arrays up to 32 long only.
    let frames: Vec<&[f32]> = motion.iter().map(|p| p.as_slice()).collect();
    let value = serde_json::json!({
        "fps": 20,
        "seed": seed,
        "representation": "rotation_vector_rad",
        "joints": MODEL_JOINTS,
        "model": {
            "provenance": model.manifest.provenance.kind,
            "weights_sha256": model.manifest.weights_sha256,
        },
        "frames": frames,
    });
    Ok(serde_json::to_string(&value)? + "\n")
}
