//! Browser transport: `fetch` with an `AbortController`. Dropping the [`Cancel`] aborts the
//! fetch, which closes the request's connection, so the service stops the render.

use js_sys::{Array, Uint8Array};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::{AbortController, Blob, FormData, Headers, RequestInit};

use super::{ApiError, Body, Request, Response};

/// Aborts its fetch when dropped.
pub struct Cancel(Option<AbortController>);

impl Drop for Cancel {
    fn drop(&mut self) {
        if let Some(c) = &self.0 {
            c.abort();
        }
    }
}

/// Starts `req`; `done` gets the response unless the fetch was aborted.
pub fn transport(req: Request, done: impl FnOnce(Result<Response, ApiError>) + 'static) -> Cancel {
    let controller = AbortController::new().ok();
    let signal = controller.as_ref().map(|c| c.signal());
    let url = req.url.clone();
    wasm_bindgen_futures::spawn_local(async move {
        let result = fetch(&req, signal.as_ref()).await;
        if signal.as_ref().is_some_and(|s| s.aborted()) {
            return;
        }
        done(result.map_err(|why| ApiError::Network { url, why: describe(&why) }));
    });
    Cancel(controller)
}

fn describe(v: &JsValue) -> String {
    if let Some(e) = v.dyn_ref::<js_sys::Error>() {
        return String::from(e.message());
    }
    v.as_string().unwrap_or_else(|| format!("{v:?}"))
}

async fn fetch(req: &Request, signal: Option<&web_sys::AbortSignal>) -> Result<Response, JsValue> {
    let init = RequestInit::new();
    init.set_method(req.method);
    init.set_signal(signal);
    let headers = Headers::new()?;
    headers.set("Accept", req.accept)?;
    match &req.body {
        Body::Empty => {}
        Body::Json(s) => {
            headers.set("Content-Type", "application/json")?;
            init.set_body(&JsValue::from_str(s));
        }
        Body::Multipart { scene, uploads } => {
            // The browser writes the multipart body and its boundary from the FormData.
            let form = FormData::new()?;
            form.append_with_str("scene", scene)?;
            for u in uploads {
                let parts = Array::of1(&Uint8Array::from(u.bytes.as_slice()));
                let blob = Blob::new_with_u8_array_sequence(&parts)?;
                form.append_with_blob_and_filename(&u.name, &blob, &u.name)?;
            }
            init.set_body(&form);
        }
    }
    init.set_headers(&headers);
    let request = web_sys::Request::new_with_str_and_init(&req.url, &init)?;
    let window = web_sys::window().ok_or_else(|| JsValue::from_str("no window"))?;
    let resp: web_sys::Response = JsFuture::from(window.fetch_with_request(&request)).await?.dyn_into()?;
    let mut out = Response { status: resp.status(), headers: Vec::new(), body: Vec::new() };
    for name in ["content-type", "server-timing", "retry-after"] {
        if let Some(v) = resp.headers().get(name)? {
            out.headers.push((name.to_owned(), v));
        }
    }
    let buf = JsFuture::from(resp.array_buffer()?).await?;
    out.body = Uint8Array::new(&buf).to_vec();
    Ok(out)
}
