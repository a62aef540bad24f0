//! Exports: the plot's data as CSV and the 3D view as PNG. In the browser each is a download
//! (a Blob behind a link clicked for the user); on the desktop a file in the export folder (the
//! working directory unless set). The tables are those the command line writes
//! ([`crate::analysis::tables`]).

use super::{GrainApp, SceneKind};
use crate::analysis::janssen;
use crate::analysis::tables;
use eframe::egui;

impl GrainApp {
    /// The current plot's data as CSV and a file name for it: the profile (silo), the force
    /// against travel (drag), or f_n against δ with Hertz's curve (impact).
    pub fn plot_csv(&self) -> Option<(String, String)> {
        match self.kind {
            SceneKind::Impact => {
                let d = self.impact()?;
                let mut csv = String::from("overlap_m,normal_force_N,hertz_force_N\n");
                for (x, f) in d.shown_trace() {
                    csv.push_str(&format!("{x:e},{f:e},{:e}\n", d.hertz.force(*x)));
                }
                Some(("grainlab-impact.csv".into(), csv))
            }
            SceneKind::Drag if self.drag().is_some_and(|d| !d.samples.is_empty()) => {
                let d = self.drag()?;
                Some(("grainlab-drag-force.csv".into(), tables::force_csv(&d.samples, d.params.start)))
            }
            _ => {
                let p = self.profile.as_ref()?;
                let theory = self.theory()?;
                let fit = janssen::analyse(p).fit.ok();
                let name = if self.kind == SceneKind::Drag { "grainlab-drag-bed-profile.csv" } else { "grainlab-profile.csv" };
                Some((name.into(), tables::profile_csv(p, &theory, fit.as_ref(), p.top_pressure)))
            }
        }
    }

    /// Writes the plot's data (see [`GrainApp::plot_csv`]); returns where it went.
    pub fn export_csv(&mut self) -> Result<String, String> {
        let (name, csv) = self.plot_csv().ok_or("no plot data yet")?;
        deliver(&self.export_dir, &name, csv.as_bytes(), "text/csv")
    }

    /// Exports the plot's CSV and says where it went (or why not) under the buttons.
    pub(super) fn export_csv_and_report(&mut self) {
        self.exported = Some(match self.export_csv() {
            Ok(w) => format!("CSV saved: {w}"),
            Err(e) => format!("CSV not saved: {e}"),
        });
    }

    /// Asks for a screenshot; the next frames crop it to the 3D view and deliver it as PNG.
    pub(super) fn request_view_png(&mut self, ctx: &egui::Context) {
        let slot = self.view_shot.clone();
        ctx.request_screenshot(move |img| *slot.lock().expect("screenshot slot") = Some(img));
    }

    /// Delivers a screenshot that has arrived, cropped to the 3D view.
    pub(super) fn finish_view_png(&mut self, ctx: &egui::Context) {
        let Some(img) = self.view_shot.lock().expect("screenshot slot").take() else { return };
        self.save_view_png(&img, ctx.pixels_per_point());
    }

    /// Crops a screenshot of the window to the 3D view and delivers it as PNG; says where it went.
    pub(super) fn save_view_png(&mut self, img: &egui::ColorImage, ppp: f32) {
        let full = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(img.size[0] as f32, img.size[1] as f32) / ppp);
        let rect = self.view_rect.unwrap_or(full);
        let (x0, y0) = ((rect.left() * ppp).max(0.0) as usize, (rect.top() * ppp).max(0.0) as usize);
        let (x1, y1) = (((rect.right() * ppp) as usize).min(img.size[0]), ((rect.bottom() * ppp) as usize).min(img.size[1]));
        let (w, h) = (x1.saturating_sub(x0), y1.saturating_sub(y0));
        let mut rgba = Vec::with_capacity(4 * w * h);
        for y in y0..y1 {
            for x in x0..x1 {
                rgba.extend_from_slice(&img.pixels[y * img.size[0] + x].to_array());
            }
        }
        let name = format!("grainlab-{}.png", super::link::scene_name(self.kind));
        let r = deliver_png(&self.export_dir, &name, rgba, w as u32, h as u32);
        self.exported = Some(r.map_or_else(|e| format!("PNG not saved: {e}"), |w| format!("view saved: {w}")));
    }
}

/// An RGBA image as a PNG for the user: on the desktop encoded by `image` and written to `dir`; in
/// the browser drawn on a 2D canvas whose `toDataURL` gives the PNG, then downloaded.
fn deliver_png(dir: &std::path::Path, name: &str, rgba: Vec<u8>, w: u32, h: u32) -> Result<String, String> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let mut png = Vec::new();
        image::RgbaImage::from_raw(w, h, rgba)
            .ok_or_else(|| "the screenshot has the wrong size".to_string())?
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| e.to_string())?;
        deliver(dir, name, &png, "image/png")
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = dir;
        canvas_png_download(name, &rgba, w, h).map(|()| format!("{name} (download)")).map_err(|e| format!("{e:?}"))
    }
}

#[cfg(target_arch = "wasm32")]
fn canvas_png_download(name: &str, rgba: &[u8], w: u32, h: u32) -> Result<(), wasm_bindgen::JsValue> {
    use wasm_bindgen::JsCast;
    let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
    let canvas: web_sys::HtmlCanvasElement = document.create_element("canvas")?.dyn_into()?;
    (canvas.set_width(w), canvas.set_height(h));
    let ctx: web_sys::CanvasRenderingContext2d = canvas.get_context("2d")?.ok_or("no 2d context")?.dyn_into()?;
    let data = web_sys::ImageData::new_with_u8_clamped_array_and_sh(wasm_bindgen::Clamped(rgba), w, h)?;
    ctx.put_image_data(&data, 0.0, 0.0)?;
    let url = canvas.to_data_url_with_type("image/png")?;
    let a: web_sys::HtmlAnchorElement = document.create_element("a")?.dyn_into()?;
    a.set_href(&url);
    a.set_download(name);
    a.click();
    Ok(())
}

/// A file for the user: downloaded in the browser, written to `dir` on the desktop.
fn deliver(dir: &std::path::Path, name: &str, bytes: &[u8], mime: &str) -> Result<String, String> {
    #[cfg(target_arch = "wasm32")]
    {
        let _ = dir;
        return download(name, bytes, mime).map(|()| format!("{name} (download)")).map_err(|e| format!("{e:?}"));
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let _ = mime;
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(path.display().to_string())
    }
}

#[cfg(target_arch = "wasm32")]
fn download(name: &str, bytes: &[u8], mime: &str) -> Result<(), wasm_bindgen::JsValue> {
    use wasm_bindgen::JsCast;
    let array = js_sys_array(bytes);
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&array, &options)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob)?;
    let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
    let a: web_sys::HtmlAnchorElement = document.create_element("a")?.dyn_into()?;
    a.set_href(&url);
    a.set_download(name);
    a.click();
    web_sys::Url::revoke_object_url(&url)?;
    Ok(())
}

/// `[Uint8Array(bytes)]`, the parts of a Blob.
#[cfg(target_arch = "wasm32")]
fn js_sys_array(bytes: &[u8]) -> wasm_bindgen::JsValue {
    let parts = js_sys::Array::new();
    parts.push(&js_sys::Uint8Array::from(bytes));
    parts.into()
}
