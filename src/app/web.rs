//! The browser entry point: `start("the_canvas")` runs the same app in a canvas, in the state
//! the page's query gives (see [`super::link`]).

use wasm_bindgen::prelude::*;

/// Starts the app in the canvas with id `canvas_id`.
#[wasm_bindgen]
pub fn start(canvas_id: String) {
    console_error_panic_hook::set_once();
    wasm_bindgen_futures::spawn_local(async move {
        let document = web_sys::window().and_then(|w| w.document()).expect("a document");
        let canvas = document
            .get_element_by_id(&canvas_id)
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
            .expect("a canvas element with the given id");
        let options = eframe::WebOptions { depth_buffer: 24, ..Default::default() };
        // The page's query is the app's state (see `link`): `?scene=silo&mu_g=0.3&theme=projector`.
        let query = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
        let start = move |cc: &eframe::CreationContext<'_>| {
            let mut app = super::GrainApp::new(cc);
            if !query.is_empty() {
                for m in app.apply_link(&query) {
                    web_sys::console::warn_1(&format!("grainlab link: {m} (default kept)").into());
                }
            }
            Ok(Box::new(app) as Box<dyn eframe::App>)
        };
        let result = eframe::WebRunner::new().start(canvas, options, Box::new(start)).await;
        if let Err(e) = result {
            web_sys::console::error_1(&format!("grainlab failed to start: {e:?}").into());
        }
    });
}

/// The worker's side, exported to `web/worker.js`: [`super::stepper::Stepper`] behind JS types.
#[wasm_bindgen]
pub struct WorkerStepper(super::stepper::Stepper);

#[wasm_bindgen]
impl WorkerStepper {
    /// A stepper with nothing to step.
    #[wasm_bindgen(constructor)]
    pub fn new() -> WorkerStepper {
        console_error_panic_hook::set_once();
        WorkerStepper(super::stepper::Stepper::new())
    }

    /// Takes the scene `kind` ("silo", "silo-loaded", "drag") from its state file, with the
    /// silo's side walls moving towards `length` × `width` (m).
    pub fn load(&mut self, kind: &str, state: &[u8], length: f64, width: f64) -> Result<(), JsValue> {
        let kind = super::link::scene_kind(kind).ok_or_else(|| JsValue::from_str(&format!("`{kind}`: not a scene of the app")))?;
        self.0.load(kind, state, (length, width)).map_err(|e| JsValue::from_str(&e.to_string()))
    }

    /// Steps for `budget_ms` of wall time; returns the steps taken.
    pub fn run(&mut self, budget_ms: f64) -> Result<f64, JsValue> {
        self.0.run(budget_ms).map(|n| n as f64).map_err(|e| JsValue::from_str(&e.to_string()))
    }

    /// Whether the run is over.
    pub fn done(&self) -> bool {
        self.0.done()
    }

    /// The scene's state file now.
    pub fn state(&self) -> Result<Vec<u8>, JsValue> {
        self.0.state().map_err(|e| JsValue::from_str(&e.to_string()))
    }
}

impl Default for WorkerStepper {
    fn default() -> WorkerStepper {
        WorkerStepper::new()
    }
}

/// The page's side of the worker: it sends the scene's state when the user changes something and
/// takes back the newest state the worker stepped to. `generation` numbers what was sent, so that
/// a state stepped from an older one is dropped.
pub struct Remote {
    worker: web_sys::Worker,
    inbox: std::rc::Rc<std::cell::RefCell<Inbox>>,
    generation: u32,
    /// The app's edit count and running flag last sent.
    pub synced: Option<(u64, bool)>,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::ErrorEvent)>,
}

/// What the worker has handed back and not yet been taken.
#[derive(Default)]
struct Inbox {
    /// Whether the worker has started (it says so once its core is loaded).
    ready: bool,
    /// Why it could not start or run, if it could not.
    failed: Option<String>,
    /// The newest state: its generation, bytes, steps taken, milliseconds and its error.
    latest: Option<Reply>,
}

/// One state from the worker.
pub struct Reply {
    generation: u32,
    /// The scene's state file.
    pub state: Vec<u8>,
    /// Steps per second of wall time since the last state handed back.
    pub steps_per_second: f64,
    /// Why the run stopped, if it did (the state is its last good one).
    pub error: Option<String>,
}

fn field(v: &JsValue, name: &str) -> JsValue {
    js_sys::Reflect::get(v, &JsValue::from_str(name)).unwrap_or(JsValue::UNDEFINED)
}

impl Remote {
    /// Starts `worker.js` (beside the page) as a module worker; `None` where the browser refuses.
    pub fn start() -> Option<Remote> {
        let options = web_sys::WorkerOptions::new();
        options.set_type(web_sys::WorkerType::Module);
        let worker = web_sys::Worker::new_with_options("./worker.js", &options)
            .map_err(|e| web_sys::console::warn_1(&format!("grainlab: no worker ({e:?}); the page steps the simulation").into()))
            .ok()?;
        let inbox = std::rc::Rc::new(std::cell::RefCell::new(Inbox::default()));
        let to = inbox.clone();
        let on_message = Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
            let m = e.data();
            let mut inbox = to.borrow_mut();
            if field(&m, "ready").is_truthy() {
                inbox.ready = true;
                return;
            }
            if let Some(f) = field(&m, "failed").as_string() {
                inbox.failed = Some(f);
                return;
            }
            let state = field(&m, "state");
            if state.is_undefined() {
                return;
            }
            let (steps, ms) = (field(&m, "steps").as_f64().unwrap_or(0.0), field(&m, "ms").as_f64().unwrap_or(0.0));
            inbox.latest = Some(Reply {
                generation: field(&m, "gen").as_f64().unwrap_or(-1.0) as u32,
                state: js_sys::Uint8Array::new(&state).to_vec(),
                steps_per_second: if ms > 0.0 { steps / (ms * 1e-3) } else { 0.0 },
                error: field(&m, "error").as_string(),
            });
        });
        let to = inbox.clone();
        let on_error = Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |e: web_sys::ErrorEvent| {
            to.borrow_mut().failed = Some(format!("the worker failed: {}", e.message()));
        });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        Some(Remote { worker, inbox, generation: 0, synced: None, _on_message: on_message, _on_error: on_error })
    }

    /// Whether the worker is there to step (started, and not failed).
    pub fn ready(&self) -> bool {
        let i = self.inbox.borrow();
        i.ready && i.failed.is_none()
    }

    /// Why the worker failed, once (the page then steps the simulation itself).
    pub fn take_failure(&self) -> Option<String> {
        self.inbox.borrow_mut().failed.take().inspect(|_| self.inbox.borrow_mut().ready = false)
    }

    /// Sends the scene to step from `state` (`kind` as the link names it), the silo's walls
    /// moving towards `target` = (L, W) (m); a newer generation, so that what was stepped from an
    /// older state is dropped.
    pub fn send(&mut self, kind: &str, state: &[u8], target: (f64, f64)) {
        self.generation += 1;
        let m = js_sys::Object::new();
        let bytes = js_sys::Uint8Array::from(state);
        let set = |k: &str, v: &JsValue| {
            let _ = js_sys::Reflect::set(&m, &JsValue::from_str(k), v);
        };
        set("gen", &JsValue::from_f64(self.generation as f64));
        set("kind", &JsValue::from_str(kind));
        set("state", &bytes);
        set("length", &JsValue::from_f64(target.0));
        set("width", &JsValue::from_f64(target.1));
        let transfer = js_sys::Array::of1(&bytes.buffer());
        if let Err(e) = self.worker.post_message_with_transfer(&m, &transfer) {
            self.inbox.borrow_mut().failed = Some(format!("the worker would not take the scene: {e:?}"));
        }
        self.inbox.borrow_mut().latest = None;
    }

    /// Stops the worker's stepping (pause, another scene, a snapshot).
    pub fn stop(&mut self) {
        self.generation += 1;
        let m = js_sys::Object::new();
        let _ = js_sys::Reflect::set(&m, &JsValue::from_str("gen"), &JsValue::from_f64(self.generation as f64));
        let _ = self.worker.post_message(&m);
        self.inbox.borrow_mut().latest = None;
    }

    /// The newest state stepped from what was last sent, if one has come since the last call;
    /// the worker is told it was taken, and hands the next one back when it has stepped on.
    pub fn take(&self) -> Option<Reply> {
        let reply = self.inbox.borrow_mut().latest.take()?;
        if reply.generation != self.generation {
            return None;
        }
        let m = js_sys::Object::new();
        let _ = js_sys::Reflect::set(&m, &JsValue::from_str("gen"), &JsValue::from_f64(self.generation as f64));
        let _ = js_sys::Reflect::set(&m, &JsValue::from_str("want"), &JsValue::TRUE);
        let _ = self.worker.post_message(&m);
        Some(reply)
    }
}
