//! The browser entry point: `start("the_canvas")` runs the same app in a canvas.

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
        let result = eframe::WebRunner::new().start(canvas, options, Box::new(|cc| Ok(Box::new(super::GrainApp::new(cc))))).await;
        if let Err(e) = result {
            web_sys::console::error_1(&format!("grainlab failed to start: {e:?}").into());
        }
    });
}
