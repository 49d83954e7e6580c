//! `/v1/openapi.json`: its title, security scheme, tags and types; the paths come from
//! the routes themselves ([`crate::api::routes`], utoipa-axum).

use crate::api;
use utoipa::OpenApi;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "consor",
        description = "Put objects away the way a household already organizes its things: the scene's placed objects say how; consor places the rest."
    ),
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
        consor_service::homes::HomeNote,
        consor_service::homes::Corrections,
        consor_service::homes::Updated,
        consor_service::homes::HomeView,
        consor_service::homes::ReceptacleView,
        consor_service::homes::RememberedObject,
        consor_service::homes::Forgotten,
    )),
    modifiers(&BearerToken),
    tags(
        (name = "consor", description = "Scenes, names and schemas"),
        (name = "homes", description = "Homes that remember: with a token file, a bearer token of the home (or `*`); without one, on a loopback address only"),
    )
)]
pub(crate) struct Document;

/// The `bearer` security scheme of the home routes (`consor serve --token-file`).
struct BearerToken;

impl utoipa::Modify for BearerToken {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "A token of the home's line in the server's --token-file (or of its \
                         `*` line); without a token file the home routes need none but \
                         answer only on a loopback address",
                    ))
                    .build(),
            ),
        );
    }
}

/// The OpenAPI document: the routes' annotations ([`api::routes`], where each route is
/// declared once) and the types they name.
pub fn openapi() -> utoipa::openapi::OpenApi {
    api::routes().split_for_parts().1
}
