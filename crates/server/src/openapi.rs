//! `/v1/openapi.json`, generated from the route annotations and types (utoipa).

use crate::api;
use axum::Json;
use utoipa::OpenApi;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "consor",
        description = "Put objects away the way a household already organizes its things: the scene's placed objects say how; consor places the rest."
    ),
    paths(api::arrange, api::knowledge, api::schemas, api::draw, api::health),
    components(schemas(
        api::ApiError,
        api::ArrangeRequest,
        api::KnowledgeRequest,
        api::SchemasRequest,
        api::DrawRequest,
        api::Health,
        consor_service::Arrangement,
        consor_service::Placement,
        consor_service::RunnerUp,
        consor_service::Question,
        consor_service::ContainerKey,
        consor_service::Limits,
        consor_service::SceneJson,
    ))
)]
struct Document;

/// The OpenAPI document.
pub fn openapi() -> utoipa::openapi::OpenApi {
    Document::openapi()
}

/// `GET /v1/openapi.json`.
pub async fn document() -> Json<utoipa::openapi::OpenApi> {
    Json(openapi())
}
