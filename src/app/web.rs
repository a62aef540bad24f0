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
