//! `GET /openapi.json`: the OpenAPI 3.1 description of every route, generated from the handlers'
//! `#[utoipa::path]` attributes and the answer types' `ToSchema` derives.
//!
//! The scene document's schema is not restated: the JSON Schema the core generates
//! (`GET /v1/schema`) is embedded as the component `Scene`, its definitions as `scene.<Name>`
//! (OpenAPI 3.1 schemas are JSON Schema 2020-12, so it is used as it is, its `$ref`s pointed at
//! the components). `GET /`, the preview, is served by its own module and described here.

use std::borrow::Cow;

use axum::response::Response;
use serde_json::Value;
use utoipa::openapi::RefOr;
use utoipa::openapi::content::ContentBuilder;
use utoipa::openapi::path::{HttpMethod, OperationBuilder};
use utoipa::openapi::response::ResponseBuilder;
use utoipa::openapi::schema::{ObjectBuilder, Schema, Type};
use utoipa::{OpenApi, PartialSchema, ToSchema};

use super::problem::Problem;
use super::render::{ImageDoc, RenderDoc};
use crate::timings::{Stats, Timings};

/// The generated description.
#[derive(OpenApi)]
#[openapi(
    info(
        title = "Tessel",
        description = "A CPU render service: a scene and the maps and models it names in, rendered and \
            composited images out. Errors are `application/problem+json` (RFC 9457). See CONTRACT.md."
    ),
    paths(
        super::healthz,
        super::readyz,
        super::metrics::metrics,
        openapi_json,
        super::default_scene,
        super::schema,
        super::validate,
        super::render::render,
    ),
    components(schemas(Problem, ImageDoc, RenderDoc, Timings, Stats, ValidateOk, SceneDocument, RenderUpload)),
    tags(
        (name = "render", description = "Rendering"),
        (name = "scenes", description = "The scene format"),
        (name = "operations", description = "Health, metrics and this description"),
        (name = "preview", description = "The browser preview"),
    )
)]
pub struct ApiDoc;

/// The scene document (schema: `GET /v1/schema`, embedded here as this component).
pub struct SceneDocument;

impl PartialSchema for SceneDocument {
    fn schema() -> RefOr<Schema> {
        // Replaced by the core's JSON Schema in `document`.
        ObjectBuilder::new().description(Some("A Tessel scene (SCENE.md)")).into()
    }
}

impl ToSchema for SceneDocument {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("Scene")
    }
}

/// A multipart render or validate body: the part `scene` and one part per upload.
pub struct RenderUpload;

impl PartialSchema for RenderUpload {
    fn schema() -> RefOr<Schema> {
        let upload = ObjectBuilder::new()
            .schema_type(Type::String)
            .content_media_type("application/octet-stream")
            .description(Some(
                "A map or model (PNG, JPEG, EXR, glTF, GLB, or a glTF buffer), the part's name being \
                 the name the scene uses",
            ));
        ObjectBuilder::new()
            .description(Some(
                "Parts: `scene` (the scene JSON) and one part per uploaded map or model, named as the scene \
                 names it. Unused uploads are ignored and listed in `warnings`.",
            ))
            .property(
                "scene",
                ObjectBuilder::new()
                    .schema_type(Type::String)
                    .content_media_type("application/json")
                    .description(Some("The scene document")),
            )
            .required("scene")
            .additional_properties(Some(upload))
            .into()
    }
}

impl ToSchema for RenderUpload {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("RenderUpload")
    }
}

/// `POST /v1/validate`'s answer for a valid scene.
#[derive(ToSchema)]
#[allow(dead_code)]
pub struct ValidateOk {
    /// Always `true`.
    ok: bool,
}

/// The complete description, as JSON.
pub fn document() -> Value {
    let mut api = ApiDoc::openapi();
    let preview = OperationBuilder::new()
        .tag("preview")
        .summary(Some("The preview"))
        .description(Some("The browser preview of the service (HTML; it loads its script and assets from /)"))
        .response(
            "200",
            ResponseBuilder::new()
                .description("The page")
                .content("text/html", ContentBuilder::new().build()),
        )
        .build();
    api.paths.add_path_operation("/", vec![HttpMethod::Get], preview);
    let mut doc = serde_json::to_value(&api).unwrap_or(Value::Null);
    embed_scene_schema(&mut doc);
    doc
}

/// Puts the core's scene JSON Schema in as the component `Scene`, its `$defs` as `scene.<Name>`.
fn embed_scene_schema(doc: &mut Value) {
    let Some(schemas) = doc.pointer_mut("/components/schemas").and_then(Value::as_object_mut) else { return };
    let mut scene = serde_json::to_value(tessel_core::scene::json_schema()).unwrap_or(Value::Null);
    let Some(root) = scene.as_object_mut() else { return };
    root.remove("$schema");
    let defs = root.remove("$defs");
    rewrite_refs(&mut scene);
    schemas.insert("Scene".to_owned(), scene);
    if let Some(Value::Object(defs)) = defs {
        for (name, mut def) in defs {
            rewrite_refs(&mut def);
            schemas.insert(format!("scene.{name}"), def);
        }
    }
}

fn rewrite_refs(v: &mut Value) {
    match v {
        Value::Object(o) => {
            if let Some(Value::String(r)) = o.get_mut("$ref") {
                if let Some(name) = r.strip_prefix("#/$defs/") {
                    *r = format!("#/components/schemas/scene.{name}");
                } else if r == "#" {
                    *r = "#/components/schemas/Scene".to_owned();
                }
            }
            o.values_mut().for_each(rewrite_refs);
        }
        Value::Array(a) => a.iter_mut().for_each(rewrite_refs),
        _ => {}
    }
}

/// `GET /openapi.json`.
#[utoipa::path(
    get,
    path = "/openapi.json",
    tag = "operations",
    summary = "This description",
    description = "The OpenAPI 3.1 description of every route.",
    responses((status = 200, description = "The OpenAPI document", body = serde_json::Value))
)]
pub(super) async fn openapi_json() -> Response {
    super::json_response(serde_json::to_vec_pretty(&document()).unwrap_or_default())
}
