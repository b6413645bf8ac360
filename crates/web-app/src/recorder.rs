//! Recording a take: the avatar view and the take's audio into a WebM (MediaRecorder, VP8 or
//! VP9 video and Opus audio, whichever the browser has).
//!
//! The video is the stream of a 2D canvas that [`FrameCapture`] paints with the avatar view's
//! frames as the page draws them (see there why not the page canvas's own stream). The audio
//! is a tap in the page's audio graph (a `MediaStreamAudioDestinationNode`) that the file
//! player and the microphone connect to while a recording runs; what plays stays as it is.

use std::cell::RefCell;
use std::rc::Rc;

use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

use crate::audio::js_message;
use crate::clock::now_ms;
use crate::frame_capture::FrameCapture;

/// Containers and codecs, preferred first: VP8, the lighter encoder, before VP9.
const MIME_TYPES: [&str; 3] = [
    "video/webm;codecs=vp8,opus",
    "video/webm;codecs=vp9,opus",
    "video/webm",
];
/// How often the recorder hands over what it has (ms): the take is not held in one piece.
const SLICE_MS: i32 = 1000;

/// A recording in progress.
pub struct Recording {
    recorder: web_sys::MediaRecorder,
    /// The audio tap the player and the microphone feed.
    pub tap: web_sys::MediaStreamAudioDestinationNode,
    mime: &'static str,
    chunks: Rc<RefCell<Vec<web_sys::Blob>>>,
    started_ms: f64,
    /// The download's name, without extension (the audio's and the seed).
    pub name: String,
    /// Where the video's frames come from.
    pub frames: FrameCapture,
    _on_data: Closure<dyn FnMut(web_sys::BlobEvent)>,
}

/// A finished recording.
pub struct Recorded {
    pub blob: web_sys::Blob,
    pub duration_s: f64,
    pub name: String,
}

impl Recording {
    /// Starts recording the avatar view, whose frames are `view_px` now, and the tap of `ctx`.
    pub fn start(
        view_px: (u32, u32),
        ctx: &web_sys::AudioContext,
        name: String,
    ) -> Result<Self, String> {
        let mime = MIME_TYPES
            .into_iter()
            .find(|m| web_sys::MediaRecorder::is_type_supported(m))
            .ok_or("this browser cannot record WebM (MediaRecorder)")?;
        let fail = |what: &str, e: JsValue| format!("recording: {what}: {}", js_message(&e));
        let frames = FrameCapture::new(view_px)?;
        let video = frames
            .canvas
            .capture_stream()
            .map_err(|e| fail("capturing the frames", e))?;
        let tap = ctx
            .create_media_stream_destination()
            .map_err(|e| fail("the audio tap", e))?;
        let stream = web_sys::MediaStream::new().map_err(|e| fail("a media stream", e))?;
        for track in video
            .get_video_tracks()
            .iter()
            .chain(tap.stream().get_audio_tracks().iter())
        {
            if let Ok(track) = track.dyn_into::<web_sys::MediaStreamTrack>() {
                stream.add_track(&track);
            }
        }
        let options = web_sys::MediaRecorderOptions::new();
        options.set_mime_type(mime);
        let recorder = web_sys::MediaRecorder::new_with_media_stream_and_media_recorder_options(
            &stream, &options,
        )
        .map_err(|e| fail("the recorder", e))?;
        let chunks = Rc::new(RefCell::new(Vec::new()));
        let sink = chunks.clone();
        let on_data =
            Closure::<dyn FnMut(web_sys::BlobEvent)>::new(move |e: web_sys::BlobEvent| {
                if let Some(blob) = e.data().filter(|b| b.size() > 0.0) {
                    sink.borrow_mut().push(blob);
                }
            });
        recorder.set_ondataavailable(Some(on_data.as_ref().unchecked_ref()));
        recorder
            .start_with_time_slice(SLICE_MS)
            .map_err(|e| fail("starting", e))?;
        Ok(Self {
            recorder,
            tap,
            mime,
            chunks,
            started_ms: now_ms(),
            name,
            frames,
            _on_data: on_data,
        })
    }

    /// Seconds since the start.
    pub fn elapsed_s(&self) -> f64 {
        (now_ms() - self.started_ms) / 1000.0
    }

    /// Stops and hands back the WebM once the recorder has delivered its last piece.
    pub async fn stop(self) -> Result<Recorded, String> {
        let duration_s = self.elapsed_s();
        let stopped = js_sys::Promise::new(&mut |resolve, _| {
            self.recorder.set_onstop(Some(&resolve));
        });
        self.recorder
            .stop()
            .map_err(|e| format!("recording: stopping: {}", js_message(&e)))?;
        wasm_bindgen_futures::JsFuture::from(stopped)
            .await
            .map_err(|e| format!("recording: stopping: {}", js_message(&e)))?;
        self.recorder.set_ondataavailable(None);
        self.recorder.set_onstop(None);
        let parts = js_sys::Array::new();
        for chunk in self.chunks.borrow().iter() {
            parts.push(chunk);
        }
        let options = web_sys::BlobPropertyBag::new();
        options.set_type(self.mime.split(';').next().unwrap_or("video/webm"));
        let blob = web_sys::Blob::new_with_blob_sequence_and_options(&parts, &options)
            .map_err(|e| format!("recording: {}", js_message(&e)))?;
        Ok(Recorded {
            blob,
            duration_s,
            name: self.name,
        })
    }
}
