//! The egui app: a control panel on the right, the avatar in the rest of the canvas.
//!
//! Each frame picks the pose (file take at the audio clock, the live motion queue, or idle
//! motion), draws the avatar into its texture and lays out the panel. Long work runs
//! elsewhere: decoding in the browser's decoder, analysis and generation in the generation
//! worker (which this starts once the adapter is known); a frame never waits for it.

use avatar::pose::{self, JointRotations};
use egui::{Color32, Pos2, Stroke};
use gesture_model::MOTION_FPS;
use wasm_bindgen_futures::spawn_local;

use crate::actions;
use crate::clock::now_ms;
use crate::live_pacing::{smoother_delay_s, speaking_at};
use crate::protocol::ToWorker;
use crate::scene::Scene;
use crate::state::{GeneratorKind, Live, Shared, LIVE_PLOT_FRAMES};
use crate::view_blit::BlitPipeline;
/// Live motion kept (for display and the BVH export): 60 s.
const LIVE_KEEP_FRAMES: usize = 60 * MOTION_FPS as usize;
/// Frames of frame-time history for the fps readout.
const FRAME_HISTORY: usize = 120;
/// Largest seed on the slider (any seed works through `?seed=` and the API).
const MAX_UI_SEED: u64 = 9999;
/// Width of the control panel, CSS pixels.
const PANEL_WIDTH: f32 = 330.0;
/// How fast the blend eases into live motion at speech (per second: half way in ~90 ms) and
/// back to idle in silence (~350 ms).
const BLEND_IN_PER_S: f32 = 8.0;
const BLEND_OUT_PER_S: f32 = 2.0;

/// Notes, for the speech onsets not drawn yet, when the frame on screen (`shown`, voice to
/// motion `latency_s` now) first reached them, and when the blend into live motion passed one
/// half after each.
fn record_onsets(live: &mut Live, shown: usize, latency_s: f64, weight: f32) {
    let fps = f64::from(MOTION_FPS);
    let play = live.play_frame;
    for o in live.onsets.iter_mut().filter(|o| o.frame <= shown) {
        let now = latency_s + (play - o.frame as f64) / fps;
        if o.drawn_latency_s.is_none() {
            o.drawn_latency_s = Some(now);
        }
        if o.blend_latency_s.is_none() && weight >= 0.5 {
            o.blend_latency_s = Some(now);
        }
    }
}

/// Parts of a frame the page can leave out (`?off=panel,plot,avatar,dither`), so that the page bench
/// can tell what a frame costs on a given adapter.
#[derive(Clone, Copy, Default)]
pub(super) struct Off {
    /// The control panel (and with it the plot).
    panel: bool,
    /// Only the F0 / power plot.
    plot: bool,
    /// The avatar (skinning, its pass and its image in the view).
    avatar: bool,
    /// egui's dithering (read when eframe starts).
    pub dither: bool,
}

impl Off {
    pub(super) fn from_url() -> Self {
        let list = url_param("off").unwrap_or_default();
        let has = |name: &str| list.split(',').any(|p| p.trim() == name);
        Self {
            panel: has("panel"),
            plot: has("plot"),
            avatar: has("avatar"),
            dither: has("dither"),
        }
    }
}

pub struct App {
    shared: Shared,
    off: Off,
    scene: Option<Scene>,
    last_frame_ms: f64,
    start_ms: f64,
    /// 0 = idle motion, 1 = the model's live motion (eased, so silence fades in and out).
    live_weight: f32,
    seed_edit: u64,
    energy_edit: f32,
}

/// A query parameter of the page address.
pub(super) fn url_param(name: &str) -> Option<String> {
    let search = web_sys::window()?.location().search().ok()?;
    web_sys::UrlSearchParams::new_with_str(&search)
        .ok()?
        .get(name)
}

impl App {
    pub fn new(cc: &eframe::CreationContext<'_>, shared: Shared) -> Result<Self, String> {
        let rs = cc
            .wgpu_render_state
            .as_ref()
            .ok_or("no wgpu render state (the page needs WebGPU or WebGL2)")?;
        let info = rs.adapter.get_info();
        let webgpu = info.backend == wgpu::Backend::BrowserWebGpu;
        let adapter = [
            info.name.as_str(),
            info.driver.as_str(),
            info.driver_info.as_str(),
        ]
        .iter()
        .filter(|s| !s.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join(" / ");
        let mut scene = None;
        {
            let mut s = shared.borrow_mut();
            s.backend = if webgpu {
                "webgpu".to_string()
            } else {
                format!("{:?}", info.backend).to_lowercase()
            };
            if s.adapter.is_empty() || !webgpu {
                s.adapter = adapter;
            }
            if s.adapter.is_empty() {
                s.adapter = "(the browser does not name it)".to_string();
            }
            let software = info.device_type == wgpu::DeviceType::Cpu
                || s.adapter.to_lowercase().contains("swiftshader");
            s.render_scale = url_param("render_scale")
                .and_then(|v| v.parse::<f32>().ok())
                .filter(|v| v.is_finite())
                .map_or(if software { 0.5 } else { 1.0 }, |v| v.clamp(0.25, 2.0));
            s.gpu_skinning = webgpu && url_param("skinning").as_deref() != Some("cpu");
            s.msaa_samples = url_param("msaa")
                .and_then(|v| v.parse::<u32>().ok())
                .map_or(
                    if software {
                        1
                    } else {
                        avatar::gpu::MSAA_SAMPLES
                    },
                    |v| if v > 1 { avatar::gpu::MSAA_SAMPLES } else { 1 },
                );
            BlitPipeline::install(
                &rs.device,
                rs.target_format,
                &mut rs.renderer.write().callback_resources,
            );
            match Scene::load(
                &rs.device,
                &rs.queue,
                &s.default_avatar,
                "default mannequin",
                s.gpu_skinning,
                s.msaa_samples,
            ) {
                Ok(sc) => {
                    s.avatar_file = Some(sc.file());
                    scene = Some(sc);
                }
                Err(e) => s.error = Some(e),
            }
            if !webgpu {
                s.notice = Some(format!(
                    "No WebGPU in this browser: drawing with {:?} (CPU skinning) and running \
                     the gestures on the CPU generator.",
                    info.backend
                ));
            }
            // The worker probes the WGSL generator (where the page has WebGPU) against the CPU
            // one, reports which it uses, then serves file takes and live input.
            s.post(ToWorker::Start {
                try_gpu: webgpu,
                forced: url_param("generator"),
                cpu_workers: url_param("cpu_workers").and_then(|n| n.parse().ok()),
            });
        }
        let (seed_edit, energy_edit) = {
            let s = shared.borrow();
            (s.seed, s.energy)
        };
        actions::write_seed_to_url(seed_edit);
        Ok(Self {
            shared,
            off: Off::from_url(),
            scene,
            last_frame_ms: now_ms(),
            start_ms: now_ms(),
            live_weight: 0.0,
            seed_edit,
            energy_edit,
        })
    }

    /// The pose to show now; advances the live motion queue.
    fn current_pose(&mut self, dt_s: f64) -> JointRotations {
        let idle = pose::idle(((now_ms() - self.start_ms) / 1000.0) as f32);
        let mut s = self.shared.borrow_mut();
        let ctx_time = s.audio_ctx.as_ref().map(|c| c.current_time());
        if let Some(live) = s.live.as_mut() {
            let available = live.motion_start + live.motion.len();
            let (Some(ctx_s), Some(started_s)) = (ctx_time, live.started_ctx_s) else {
                return idle;
            };
            if available == 0 {
                return idle;
            }
            // The frame for `now - delay` on the audio clock (the delay grows when frames
            // come late), blended between the two frames around it.
            live.play_frame = live
                .schedule
                .frame_at(ctx_s - started_s, dt_s, available)
                .max(live.motion_start as f64);
            let i = live.play_frame - live.motion_start as f64;
            let frames = live.motion.make_contiguous();
            let model = pose::sample(frames, 1.0, i as f32);
            // The blend follows the frame on screen, not the newest features (which are
            // ahead of it by the whole delay).
            let shown = live.play_frame.floor() as usize;
            let speaking = speaking_at(&live.features, live.features_start, shown);
            let (target, rate) = if speaking {
                (1.0, BLEND_IN_PER_S)
            } else {
                (0.0, BLEND_OUT_PER_S)
            };
            self.live_weight += (target - self.live_weight) * (dt_s as f32 * rate).min(1.0);
            while live.motion.len() > LIVE_KEEP_FRAMES {
                live.motion.pop_front();
                live.motion_start += 1;
            }
            // Voice to motion: the audio time of the frame on screen, plus the smoother's
            // delay in the gestures' band.
            let fps = f64::from(MOTION_FPS);
            let latency = ctx_s - started_s - live.play_frame / fps + smoother_delay_s();
            record_onsets(live, shown, latency, self.live_weight);
            s.latency_s = Some(latency);
            return pose::blend(&idle, &model, self.live_weight);
        }
        let t = s.player.as_mut().map(|p| p.position_s());
        if let (Some(t), Some(take)) = (t, s.take.as_ref()) {
            if !take.motion.is_empty() {
                return pose::sample(&take.motion, MOTION_FPS as f32, t as f32);
            }
        }
        idle
    }

    fn handle_avatar_request(&mut self, rs: &egui_wgpu::RenderState) {
        let request = self.shared.borrow_mut().avatar_request.take();
        let Some((bytes, name)) = request else {
            return;
        };
        let (compute, samples) = {
            let s = self.shared.borrow();
            (s.gpu_skinning, s.msaa_samples)
        };
        let outcome =
            Scene::load(&rs.device, &rs.queue, &bytes, &name, compute, samples).map(|scene| {
                self.shared.borrow_mut().avatar_file = Some(scene.file());
                self.scene = Some(scene);
            });
        let mut s = self.shared.borrow_mut();
        match &outcome {
            Ok(()) => {
                s.avatar_name = name;
                s.error = None;
            }
            Err(e) => s.error = Some(e.clone()),
        }
        s.avatar_outcome = Some(outcome);
    }

    fn handle_dropped_files(&self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            let shared = self.shared.clone();
            spawn_local(async move {
                let name = file
                    .path()
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "dropped file".to_string());
                match file.bytes_async().await {
                    Ok(bytes)
                        if [".glb", ".vrm"]
                            .iter()
                            .any(|ext| name.to_lowercase().ends_with(ext)) =>
                    {
                        let mut s = shared.borrow_mut();
                        s.avatar_outcome = None;
                        s.avatar_request = Some((bytes, name));
                    }
                    Ok(bytes) => {
                        let _ = actions::load_audio_bytes(&shared, bytes, &name).await;
                    }
                    Err(e) => shared.borrow_mut().error = Some(format!("{name}: {e}")),
                }
            });
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        let shared = self.shared.clone();
        ui.heading("Gesticulate");
        ui.label("Speak or play a file: the avatar gestures along with your voice.");
        {
            let s = shared.borrow();
            if let Some(n) = &s.notice {
                ui.colored_label(Color32::from_rgb(230, 180, 60), n);
            }
        }
        let error = shared.borrow().error.clone();
        if let Some(e) = error {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(Color32::from_rgb(240, 90, 80), e.to_string());
                if ui.small_button("dismiss").clicked() {
                    shared.borrow_mut().error = None;
                }
            });
        }
        if let Some(p) = shared.borrow().progress.clone() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(p);
            });
        }
        ui.separator();

        // Microphone.
        let (mic_on, level) = {
            let s = shared.borrow();
            (
                s.mic_handle.is_some(),
                s.live.as_ref().map_or(0.0, |l| l.level),
            )
        };
        ui.horizontal(|ui| {
            let label = if mic_on {
                "Stop microphone"
            } else {
                "Start microphone"
            };
            if ui.button(label).clicked() {
                if mic_on {
                    actions::stop_mic(&shared);
                } else {
                    let sh = shared.clone();
                    spawn_local(async move {
                        let _ = actions::start_mic(&sh).await;
                    });
                }
            }
            let db = 20.0 * level.max(1e-5).log10();
            ui.add(
                egui::ProgressBar::new(((db + 60.0) / 60.0).clamp(0.0, 1.0))
                    .desired_width(90.0)
                    .text(format!("{db:.0} dB")),
            );
        });

        // File.
        ui.horizontal(|ui| {
            if ui.button("Open audio file…").clicked() {
                let sh = shared.clone();
                let picked =
                    actions::pick_file("audio/*,.wav,.mp3,.ogg,.flac", move |bytes, name| {
                        spawn_local(async move {
                            let _ = actions::load_audio_bytes(&sh, bytes, &name).await;
                        });
                    });
                if let Err(e) = picked {
                    shared.borrow_mut().error = Some(e);
                }
            }
            ui.label("or drop one here");
        });
        {
            let mut s = shared.borrow_mut();
            let name = s.take.as_ref().map(|t| t.name.clone());
            if let (Some(player), Some(name)) = (s.player.as_mut(), name) {
                let mut t = player.position_s();
                let playing = player.is_playing();
                let mut failure = None;
                ui.horizontal(|ui| {
                    if ui.button(if playing { "Pause" } else { "Play" }).clicked() {
                        if playing {
                            player.pause();
                        } else if let Err(e) = player.play_from(t) {
                            failure = Some(e);
                        }
                    }
                    let slider = egui::Slider::new(&mut t, 0.0..=player.duration_s)
                        .suffix(" s")
                        .fixed_decimals(1);
                    if ui.add(slider).changed() {
                        if let Err(e) = player.seek(t) {
                            failure = Some(e);
                        }
                    }
                });
                ui.small(name);
                if let Some(e) = failure {
                    s.error = Some(e);
                }
            }
        }
        ui.separator();

        // Seed.
        ui.horizontal(|ui| {
            ui.label("Seed");
            let response = ui.add(egui::Slider::new(&mut self.seed_edit, 0..=MAX_UI_SEED));
            let mut chosen = None;
            if response.changed() {
                chosen = Some(self.seed_edit);
            }
            if ui.button("Resample").clicked() {
                let seed = (js_sys::Math::random() * (MAX_UI_SEED + 1) as f64) as u64;
                self.seed_edit = seed;
                chosen = Some(seed);
            }
            if let Some(seed) = chosen {
                let sh = shared.clone();
                spawn_local(async move {
                    let _ = actions::set_seed(&sh, seed).await;
                });
            }
        });

        // Energy: applied when the slider is let go (every drag step would regenerate).
        ui.horizontal(|ui| {
            ui.label("Energy");
            let range = gesture_model::energy::MIN_ENERGY..=gesture_model::energy::MAX_ENERGY;
            let response = ui.add(egui::Slider::new(&mut self.energy_edit, range).step_by(0.05));
            if response.drag_stopped() || (response.changed() && !response.dragged()) {
                let (sh, energy) = (shared.clone(), self.energy_edit);
                spawn_local(async move {
                    let _ = actions::set_energy(&sh, energy).await;
                });
            }
        });

        // Avatar and export.
        ui.horizontal(|ui| {
            if ui.button("Load avatar (.glb, .vrm)…").clicked() {
                let sh = shared.clone();
                let picked =
                    actions::pick_file(".glb,.vrm,model/gltf-binary", move |bytes, name| {
                        let mut s = sh.borrow_mut();
                        s.avatar_outcome = None;
                        s.avatar_request = Some((bytes, name));
                    });
                if let Err(e) = picked {
                    shared.borrow_mut().error = Some(e);
                }
            }
            if ui.button("Default avatar").clicked() {
                let mut s = shared.borrow_mut();
                let bytes = s.default_avatar.clone();
                s.avatar_request = Some((bytes, "default mannequin".to_string()));
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Download BVH").clicked() {
                if let Err(e) = actions::export_bvh(&shared) {
                    shared.borrow_mut().error = Some(e);
                }
            }
            if ui.button("Download glTF").clicked() {
                if let Err(e) = actions::export_glb(&shared) {
                    shared.borrow_mut().error = Some(e);
                }
            }
            let recording_s = shared.borrow().recording.as_ref().map(|r| r.elapsed_s());
            match recording_s {
                None => {
                    if ui.button("Record").clicked() {
                        if let Err(e) = actions::start_recording(&shared) {
                            shared.borrow_mut().error = Some(e);
                        }
                    }
                }
                Some(t) => {
                    let label = format!(
                        "Stop recording {}:{:02}",
                        (t / 60.0) as u32,
                        (t % 60.0) as u32
                    );
                    if ui.button(label).clicked() {
                        let sh = shared.clone();
                        spawn_local(async move {
                            if let Err(e) = actions::stop_recording(&sh).await {
                                sh.borrow_mut().error = Some(e);
                            }
                        });
                    }
                }
            }
            if ui.button("Download WAV").clicked() {
                if let Err(e) = actions::export_wav(&shared) {
                    shared.borrow_mut().error = Some(e);
                }
            }
        });
        ui.separator();
        if !self.off.plot {
            self.plot(ui);
            ui.separator();
        }
        self.readouts(ui);
    }

    /// F0 (semitones) and power (dB) over the last seconds, chunk boundaries marked.
    fn plot(&self, ui: &mut egui::Ui) {
        let s = self.shared.borrow();
        let hop = s.manifest.chunk.hop_frames;
        let window = LIVE_PLOT_FRAMES;
        let (frames, first, chunks): (Vec<[f32; 3]>, usize, Vec<usize>) =
            if let Some(live) = s.live.as_ref() {
                (
                    live.features.iter().copied().collect(),
                    live.features_start,
                    live.chunk_starts.iter().copied().collect(),
                )
            } else if let Some(take) = s.take.as_ref() {
                let chunks = (0..take.features.len()).step_by(hop.max(1)).collect();
                (take.features.clone(), 0, chunks)
            } else {
                (Vec::new(), 0, Vec::new())
            };
        drop(s);
        ui.label("F0 (semitones, blue) and power (dB, orange)");
        let (rect, _) = ui.allocate_exact_size(
            egui::vec2(ui.available_width(), 110.0),
            egui::Sense::hover(),
        );
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 3.0, Color32::from_gray(24));
        // Show the latest `window` frames (live) or the frames around the playback (file).
        let live = self.shared.borrow().live.is_some();
        let end = match (live, self.file_position_frame()) {
            (true, _) => first + frames.len(),
            (false, Some(p)) => (p + window / 4)
                .min(frames.len())
                .max(window.min(frames.len())),
            (false, None) => frames.len().min(window),
        };
        let start = end.saturating_sub(window).max(first);
        let x_of = |frame: usize| {
            rect.left() + rect.width() * (frame.saturating_sub(start)) as f32 / window as f32
        };
        for &c in &chunks {
            if c >= start && c < end {
                let x = x_of(c);
                painter.line_segment(
                    [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
                    Stroke::new(1.0, Color32::from_gray(70)),
                );
            }
        }
        let y = |v: f32, lo: f32, hi: f32| {
            rect.bottom() - rect.height() * ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
        };
        let slice = |a: usize, b: usize| -> &[[f32; 3]] {
            let (a, b) = (a.saturating_sub(first), b.saturating_sub(first));
            frames.get(a.min(b)..b.min(frames.len())).unwrap_or(&[])
        };
        let visible = slice(start, end);
        let power: Vec<Pos2> = visible
            .iter()
            .enumerate()
            .map(|(i, f)| Pos2::new(x_of(start + i), y(f[0], -70.0, 0.0)))
            .collect();
        painter.line(power, Stroke::new(1.2, Color32::from_rgb(240, 160, 60)));
        for (i, f) in visible.iter().enumerate() {
            if f[2] > 0.0 {
                let p = Pos2::new(x_of(start + i), y(f[1], 35.0, 80.0));
                painter.circle_filled(p, 1.5, Color32::from_rgb(90, 160, 255));
            }
        }
        if let Some(p) = self.file_position_frame() {
            if p >= start && p < end {
                let x = x_of(p);
                painter.line_segment(
                    [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
                    Stroke::new(1.5, Color32::WHITE),
                );
            }
        }
    }

    /// The file playback position as a motion frame, when a file plays and no mic runs.
    fn file_position_frame(&self) -> Option<usize> {
        let mut s = self.shared.borrow_mut();
        if s.live.is_some() {
            return None;
        }
        let t = s.player.as_mut()?.position_s();
        Some((t * f64::from(MOTION_FPS)) as usize)
    }

    fn readouts(&self, ui: &mut egui::Ui) {
        let s = self.shared.borrow();
        egui::Grid::new("readouts").num_columns(2).show(ui, |ui| {
            let mut row = |k: &str, v: String| {
                ui.label(k);
                ui.add(egui::Label::new(egui::RichText::new(v).monospace()).wrap());
                ui.end_row();
            };
            row("backend", s.backend.clone());
            row("adapter", s.adapter.clone());
            row(
                "generator",
                match s.generator_kind {
                    GeneratorKind::Gpu => "WGSL on WebGPU (in a worker)".to_string(),
                    GeneratorKind::Cpu if s.cpu_workers == 2 => {
                        "CPU, wasm (in two workers)".to_string()
                    }
                    GeneratorKind::Cpu => "CPU, wasm (in a worker)".to_string(),
                },
            );
            row("fps", format!("{:.0}", s.fps()));
            row(
                "generator",
                format!("{:.1} ms / chunk", s.last_generator_ms),
            );
            row("chunks", s.chunks_generated.to_string());
            row(
                "voice → motion",
                s.latency_s
                    .map_or("–".to_string(), |l| format!("{:.2} s", l.max(0.0))),
            );
            row("avatar", s.avatar_name.clone());
            if let Some(file) = s.avatar_file.as_ref() {
                row("bones", file.retarget.summary());
            }
        });
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let now = now_ms();
        let dt_ms = (now - self.last_frame_ms).max(0.0);
        self.last_frame_ms = now;
        {
            let mut s = self.shared.borrow_mut();
            s.frame_ms.push_back(dt_ms);
            while s.frame_ms.len() > FRAME_HISTORY {
                s.frame_ms.pop_front();
            }
        }
        let ctx = ui.ctx().clone();
        self.handle_dropped_files(&ctx);
        let Some(rs) = frame.wgpu_render_state().cloned() else {
            return;
        };
        self.handle_avatar_request(&rs);
        let rotations = self.current_pose(dt_ms / 1000.0);
        self.shared.borrow_mut().pose = pose::vector_of(&rotations);

        if !self.off.panel {
            egui::Panel::right("controls")
                .exact_size(PANEL_WIDTH)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui));
                });
        }
        // The avatar's picture covers the whole central panel: filling it first would only
        // cost fragments (software rasterisers pay for each).
        let central = if self.scene.is_some() && !self.off.avatar {
            egui::CentralPanel::default().frame(egui::Frame::NONE)
        } else {
            egui::CentralPanel::default()
        };
        central.show(ui, |ui| {
            let rect = ui.available_rect_before_wrap();
            self.shared.borrow_mut().view_rect =
                [rect.left(), rect.top(), rect.width(), rect.height()];
            let ppp = ctx.pixels_per_point();
            let (w, h) = (
                (rect.width() * ppp).round() as u32,
                (rect.height() * ppp).round() as u32,
            );
            let scale = self.shared.borrow().render_scale;
            let (w, h) = (
                (w as f32 * scale).round() as u32,
                (h as f32 * scale).round() as u32,
            );
            if self.off.avatar {
            } else if let Some(scene) = self.scene.as_mut() {
                let drawn = {
                    let mut s = self.shared.borrow_mut();
                    let capture = s.recording.as_mut().map(|r| &mut r.frames);
                    let drawn = scene.render(&rs, &rotations, w, h, capture);
                    if let Ok((_, size_px)) = &drawn {
                        s.view_px = Some(*size_px);
                    }
                    drawn
                };
                match drawn {
                    Ok((picture, _)) => {
                        ui.painter().add(picture.paint(rect));
                    }
                    Err(e) => self.shared.borrow_mut().error = Some(e),
                }
            } else {
                let pose = self.shared.borrow().pose;
                ui.label("Current pose (rotation vectors, radians):");
                for (j, name) in gesture_model::skeleton::MODEL_JOINTS.iter().enumerate() {
                    ui.monospace(format!(
                        "{name:>14} {:+.3} {:+.3} {:+.3}",
                        pose[3 * j],
                        pose[3 * j + 1],
                        pose[3 * j + 2]
                    ));
                }
            }
        });
        let mut s = self.shared.borrow_mut();
        s.frames_rendered += 1;
        if s.first_frame_ms.is_none() && s.frames_rendered >= 2 {
            s.first_frame_ms = Some(now_ms());
        }
        drop(s);
        ctx.request_repaint();
    }
}
