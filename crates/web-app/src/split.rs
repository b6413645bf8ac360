//! Split runs of the CPU generator: one chunk with each GRU layer's two directions on two
//! workers, for the single-chunk runs of live input and a file take's chain of chunks (a batch
//! of one has no chunks to share out, and the wasm build has no threads).
//!
//! The generation worker runs the forward direction and a helper worker the reverse one, each
//! with a [`FastGenerator`] of its own ([`FastGenerator::split_layer1`] says what each side
//! computes; the poses have the same bits as a run on one worker). Per chunk the generation
//! worker:
//! 1. posts the chunk to the helper, runs its own step 1 and posts its GRU-1 states;
//! 2. waits for the helper's GRU-1 states and runs step 2 (the helper does the same with the
//!    forward states meanwhile);
//! 3. waits for the helper's GRU-2 states and runs step 3, the output.
//!
//! While it waits, the worker's event loop goes on analysing microphone blocks.
//!
//! The helper is the same wasm module in a nested dedicated worker (`web/js/split-worker.js`,
//! started by `web/js/gen-worker.js`), whose messages land in [`split_worker_message`]. Where it
//! cannot start, fails, or does not answer within [`REPLY_TIMEOUT_MS`], the generation worker
//! drops it and runs whole chunks on its own.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use gesture_model::fast::Direction;
use gesture_model::{ChunkInput, FastGenerator, Model};
use js_sys::Float32Array;
use wasm_bindgen::prelude::*;

use crate::clock::{wait_until_woken, wake};
use crate::protocol::{post_to_parent, FromSplit, ToSplit};

/// How long the generation worker waits for one reply of the helper before it gives up on
/// it: far beyond a step's few milliseconds, well short of a stalled page.
pub const REPLY_TIMEOUT_MS: i32 = 3000;

/// The generation worker's end of the helper.
pub struct SplitHelper {
    worker: web_sys::Worker,
    replies: Rc<RefCell<Replies>>,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::ErrorEvent)>,
    /// The newest run's number (replies of older, failed runs are skipped).
    run: u64,
    /// The model's manifest JSON and safetensors bytes, kept until [`SplitHelper::start`]
    /// sends them: a helper that will not be used never loads the model.
    model: Option<(Vec<u8>, Vec<u8>)>,
}

/// The helper's replies not yet taken, and the waiting step's wake-up.
#[derive(Default)]
struct Replies {
    queue: VecDeque<Result<FromSplit, String>>,
    waker: Option<js_sys::Function>,
}

impl Replies {
    fn push(cell: &RefCell<Replies>, reply: Result<FromSplit, String>) {
        let waker = {
            let mut r = cell.borrow_mut();
            r.queue.push_back(reply);
            r.waker.take()
        };
        wake(waker);
    }
}

impl SplitHelper {
    /// Takes over `worker` (a started `split-worker.js`).
    pub fn new(worker: web_sys::Worker) -> Self {
        let replies = Rc::new(RefCell::new(Replies::default()));
        let on_message = {
            let replies = replies.clone();
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                Replies::push(&replies, FromSplit::decode(&e.data()));
            })
        };
        let on_error = {
            let replies = replies.clone();
            Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |e: web_sys::ErrorEvent| {
                Replies::push(
                    &replies,
                    Err(format!("the split helper worker failed: {}", e.message())),
                );
            })
        };
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        Self {
            worker,
            replies,
            _on_message: on_message,
            _on_error: on_error,
            run: 0,
            model: None,
        }
    }

    fn send(&self, message: ToSplit) -> Result<(), String> {
        let (data, transfer) = message.encode();
        self.worker
            .post_message_with_transfer(&data, &transfer)
            .map_err(|e| format!("cannot post to the split helper: {e:?}"))
    }

    /// Keeps the model (the manifest's JSON and the safetensors bytes) for [`Self::start`].
    pub fn set_model(&mut self, manifest: Vec<u8>, weights: Vec<u8>) {
        self.model = Some((manifest, weights));
    }

    /// Sends the helper the model and waits until it has loaded it.
    pub async fn start(&mut self) -> Result<(), String> {
        let (manifest, weights) = self
            .model
            .take()
            .ok_or("the split helper has no model to load")?;
        self.send(ToSplit::Init {
            manifest,
            weights: js_sys::Uint8Array::from(weights.as_slice()),
        })?;
        match self.reply().await? {
            FromSplit::Loaded => Ok(()),
            FromSplit::Failed { message, .. } => Err(message),
            other => Err(format!("the split helper sent `{}` first", other.kind())),
        }
    }

    /// The helper's next reply, or an error after [`REPLY_TIMEOUT_MS`] without one.
    async fn reply(&self) -> Result<FromSplit, String> {
        if let Some(reply) = self.replies.borrow_mut().queue.pop_front() {
            return reply;
        }
        wait_until_woken(
            |resolve| self.replies.borrow_mut().waker = Some(resolve),
            Some(REPLY_TIMEOUT_MS),
        )
        .await;
        self.replies.borrow_mut().queue.pop_front().unwrap_or_else(|| {
            Err(format!(
                "the split helper did not answer within {REPLY_TIMEOUT_MS} ms"
            ))
        })
    }

    /// The reverse states of run `run` after step `layer`.
    async fn states(&self, run: u64, layer: u8) -> Result<Vec<f32>, String> {
        loop {
            match self.reply().await? {
                FromSplit::States {
                    run: r,
                    layer: l,
                    states,
                } if r == run && l == layer => return Ok(states.to_vec()),
                // A failed run's late reply.
                FromSplit::States { run: r, .. } | FromSplit::Failed { run: r, .. } if r < run => {}
                FromSplit::Failed { message, .. } => return Err(message),
                other => {
                    return Err(format!(
                        "the split helper sent `{}` out of turn",
                        other.kind()
                    ))
                }
            }
        }
    }

    /// One chunk, `generator` running the forward side: its poses (`frames x pose_dim`).
    pub async fn run(
        &mut self,
        generator: &mut FastGenerator,
        input: &ChunkInput,
    ) -> Result<Vec<f32>, String> {
        self.run += 1;
        let run = self.run;
        self.send(ToSplit::Layer1 {
            run,
            audio: Float32Array::from(input.audio.as_slice()),
            z: Float32Array::from(input.z.as_slice()),
            seed: Float32Array::from(input.seed.as_slice()),
        })?;
        let forward = generator
            .split_layer1(input, Direction::Forward)
            .map_err(|e| e.to_string())?;
        self.send(ToSplit::Layer2 {
            run,
            states: Float32Array::from(forward),
        })?;
        let reverse = self.states(run, 1).await?;
        generator
            .split_layer2(&reverse)
            .map_err(|e| e.to_string())?;
        let reverse = self.states(run, 2).await?;
        let mut poses = vec![0.0; generator.output_len()];
        generator
            .split_output(&reverse, &mut poses)
            .map_err(|e| e.to_string())?;
        Ok(poses)
    }
}

impl Drop for SplitHelper {
    fn drop(&mut self) {
        self.worker.set_onmessage(None);
        self.worker.set_onerror(None);
        self.worker.terminate();
    }
}

thread_local! {
    /// The helper's generator, once loaded.
    static HELPER: RefCell<Option<FastGenerator>> = const { RefCell::new(None) };
}

/// `splitWorkerMessage(data)`: called by `split-worker.js` for every message from the
/// generation worker. Every message gets one reply; a bad one gets a readable failure.
#[wasm_bindgen(js_name = splitWorkerMessage)]
pub fn split_worker_message(data: JsValue) {
    let reply = match ToSplit::decode(&data) {
        Ok(message) => helper_step(message),
        Err(e) => FromSplit::Failed {
            run: 0,
            message: format!("the split helper got a bad message: {e}"),
        },
    };
    post_to_parent(reply.encode());
}

fn helper_step(message: ToSplit) -> FromSplit {
    let (run, result) = match message {
        ToSplit::Init { manifest, weights } => {
            let loaded = Model::from_bytes(&manifest, &weights.to_vec())
                .and_then(|model| FastGenerator::new(&model.weights, 1));
            return match loaded {
                Ok(generator) => {
                    HELPER.with_borrow_mut(|h| *h = Some(generator));
                    FromSplit::Loaded
                }
                Err(e) => FromSplit::Failed {
                    run: 0,
                    message: format!("the split helper cannot load the model: {e}"),
                },
            };
        }
        ToSplit::Layer1 {
            run,
            audio,
            z,
            seed,
        } => {
            let input = ChunkInput {
                audio: audio.to_vec(),
                z: z.to_vec(),
                seed: seed.to_vec(),
            };
            (run, with_generator(1, |g| g.split_layer1(&input, Direction::Reverse)))
        }
        ToSplit::Layer2 { run, states } => {
            let states = states.to_vec();
            (run, with_generator(2, |g| g.split_layer2(&states)))
        }
    };
    match result {
        Ok((layer, states)) => FromSplit::States {
            run,
            layer,
            states,
        },
        Err(message) => FromSplit::Failed { run, message },
    }
}

/// Runs step `layer` on the helper's generator; its states as a `Float32Array`.
fn with_generator(
    layer: u8,
    step: impl FnOnce(&mut FastGenerator) -> Result<&[f32], gesture_model::ModelError>,
) -> Result<(u8, Float32Array), String> {
    HELPER.with_borrow_mut(|h| {
        let generator = h
            .as_mut()
            .ok_or("the split helper has no model yet".to_string())?;
        let states = step(generator).map_err(|e| format!("split step {layer}: {e}"))?;
        Ok((layer, Float32Array::from(states)))
    })
}
