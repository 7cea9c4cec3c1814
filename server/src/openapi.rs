//! The hand-written OpenAPI 3 description of the whole API, served at `/api/v1/openapi.json`.

use serde_json::{Value, json};

fn error_response(description: &str) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}}})
}

fn json_response(description: &str, schema: &str) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": {"$ref": format!("#/components/schemas/{schema}")}}}})
}

fn id_param() -> Value {
    json!({"name": "id", "in": "path", "required": true, "schema": {"type": "string"}})
}

fn scene_body() -> Value {
    json!({
        "required": true,
        "description": "A scene file. Overrides as repeated `X-Grainflow-Override: key=value` headers.",
        "content": {
            "application/toml": {"schema": {"type": "string"}},
            "application/json": {"schema": {"type": "object"}}
        }
    })
}

/// The OpenAPI document.
pub fn document() -> Value {
    let job = json!({"$ref": "#/components/schemas/JobView"});
    let mut doc = json!({
        "openapi": "3.0.3",
        "info": {"title": "grainflow simulation service", "version": env!("CARGO_PKG_VERSION")},
        "servers": [{"url": "/api/v1"}],
        "paths": {
            "/jobs": {
                "post": {
                    "summary": "Submit a scene as a new job",
                    "parameters": [
                        {"name": "owner", "in": "query", "schema": {"type": "string"}},
                        {"name": "X-Grainflow-Owner", "in": "header", "schema": {"type": "string"}}
                    ],
                    "requestBody": scene_body(),
                    "responses": {
                        "201": json_response("The queued job", "JobView"),
                        "413": error_response("Body too large"),
                        "415": error_response("Unsupported content type"),
                        "422": error_response("Invalid scene; every error in details")
                    }
                },
                "get": {
                    "summary": "List jobs, newest first",
                    "parameters": [
                        {"name": "state", "in": "query", "schema": {"$ref": "#/components/schemas/JobState"}},
                        {"name": "limit", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 500, "default": 50}},
                        {"name": "offset", "in": "query", "schema": {"type": "integer", "minimum": 0, "default": 0}}
                    ],
                    "responses": {"200": json_response("One page of jobs", "JobList"), "400": error_response("Bad filter")}
                }
            },
            "/jobs/{id}": {
                "get": {"summary": "Show a job", "parameters": [id_param()],
                        "responses": {"200": json_response("The job", "JobView"), "404": error_response("No such job")}},
                "delete": {"summary": "Delete a finished job and its files", "parameters": [id_param()],
                           "responses": {"204": {"description": "Deleted"}, "404": error_response("No such job"), "409": error_response("Job not finished")}}
            },
            "/jobs/{id}/scene": {
                "get": {"summary": "The job's canonical scene (JSON), as stored at submission", "parameters": [id_param()],
                        "responses": {"200": {"description": "The scene", "content": {"application/json": {"schema": {"type": "object"}}}}, "404": error_response("No such job")}}
            },
            "/jobs/{id}/cancel": {
                "post": {"summary": "Cancel a queued or running job", "parameters": [id_param()],
                         "responses": {"200": json_response("The job after the request", "JobView"), "404": error_response("No such job")}}
            },
            "/jobs/{id}/stream": {
                "get": {
                    "summary": "Websocket of state, progress, probe rows (JSON text) and snapshot frames (binary, layout GFFR v1)",
                    "parameters": [id_param()],
                    "responses": {"101": {"description": "Switching to websocket; text messages are StreamMessage"}, "404": error_response("No such job")}
                }
            },
            "/jobs/{id}/results": {
                "get": {"summary": "Manifest and file list", "parameters": [id_param()],
                        "responses": {"200": json_response("Results", "ResultsView"), "404": error_response("No results")}}
            },
            "/jobs/{id}/results/archive": {
                "get": {"summary": "All result files as one tar archive (streamed)", "parameters": [id_param()],
                        "responses": {"200": {"description": "tar archive", "content": {"application/x-tar": {"schema": {"type": "string", "format": "binary"}}}}, "404": error_response("No results")}}
            },
            "/jobs/{id}/results/files/{path}": {
                "get": {"summary": "One result file", "parameters": [id_param(), {"name": "path", "in": "path", "required": true, "schema": {"type": "string"}}],
                        "responses": {"200": {"description": "The file", "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}}}, "400": error_response("Path leaves the job directory"), "404": error_response("No such file")}}
            },
            "/scenes/validate": {
                "post": {"summary": "Validate a scene", "requestBody": scene_body(),
                         "responses": {"200": json_response("Canonical scene (estimate null until the solver has one)", "ValidateResponse"), "422": error_response("Invalid scene")}}
            },
            "/health": {"get": {"summary": "Liveness and database check", "responses": {"200": {"description": "ok"}, "500": error_response("Database unreachable")}}},
            "/openapi.json": {"get": {"summary": "This document", "responses": {"200": {"description": "OpenAPI 3 document"}}}}
        },
        "components": {"schemas": {
            "JobState": {"type": "string", "enum": ["queued", "running", "cancelling", "succeeded", "failed", "cancelled"]},
            "JobProgress": {"type": "object", "properties": {"time_s": {"type": "number"}, "step": {"type": "integer"}, "fraction": {"type": "number"}}},
            "JobView": {"type": "object", "properties": {
                "id": {"type": "string"}, "state": {"$ref": "#/components/schemas/JobState"},
                "owner": {"type": "string"}, "scene_name": {"type": "string"}, "scene_sha256": {"type": "string"},
                "submitted_at": {"type": "string", "format": "date-time"},
                "started_at": {"type": "string", "format": "date-time", "nullable": true},
                "finished_at": {"type": "string", "format": "date-time", "nullable": true},
                "attempts": {"type": "integer"}, "max_attempts": {"type": "integer"},
                "progress": {"$ref": "#/components/schemas/JobProgress"},
                "error": {"type": "string", "nullable": true}, "diagnosis": {"type": "object", "nullable": true},
                "result_location": {"type": "string", "nullable": true}, "result_size_bytes": {"type": "integer", "nullable": true},
                "links": {"type": "object", "additionalProperties": {"type": "string"}}
            }},
            "JobList": {"type": "object", "properties": {
                "jobs": {"type": "array", "items": job}, "total": {"type": "integer"},
                "limit": {"type": "integer"}, "offset": {"type": "integer"}, "next_offset": {"type": "integer", "nullable": true}
            }},
            "ResultsView": {"type": "object", "properties": {
                "job_id": {"type": "string"}, "state": {"$ref": "#/components/schemas/JobState"},
                "manifest": {"type": "object", "nullable": true},
                "files": {"type": "array", "items": {"type": "object", "properties": {"path": {"type": "string"}, "size_bytes": {"type": "integer"}}}},
                "total_size_bytes": {"type": "integer"}, "archive": {"type": "string"}
            }},
            "ValidateResponse": {"type": "object", "properties": {
                "valid": {"type": "boolean"}, "scene_name": {"type": "string"}, "scene_sha256": {"type": "string"},
                "canonical_scene": {"type": "object"}, "estimate": {"type": "object", "nullable": true}
            }},
            "StreamMessage": {"type": "object", "description": "Tagged by `type`: state {job}, progress {progress}, probes {epoch, probes: [ProbeSeriesRows]}, final {job}. A watcher's first `probes` message holds every row so far; later ones the new rows.",
                "properties": {"type": {"type": "string", "enum": ["state", "progress", "probes", "final"]}}},
            "ProbeSeriesRows": {"type": "object", "description": "Rows start..start+len of one time-series probe (front, energy, discharge, wall_force, normal_velocity, compression), one per CSV row of probes/<name>.csv; keep the first `start` rows and replace the rest. A changed epoch (a new attempt, or the run halved its rows past 2000) restarts every probe at 0. Non-finite values are null.",
                "properties": {
                    "name": {"type": "string"}, "kind": {"type": "string"},
                    "columns": {"type": "array", "items": {"type": "string"}, "description": "CSV header names with SI units, time_s first"},
                    "start": {"type": "integer"},
                    "rows": {"type": "array", "items": {"type": "array", "items": {"type": "number", "nullable": true}}}
                }},
            "ErrorBody": {"type": "object", "properties": {"error": {"type": "object", "properties": {
                "code": {"type": "string"}, "message": {"type": "string"}, "details": {}
            }}}}
        }}
    });
    add_users_quotas_sweeps(&mut doc);
    doc
}

/// The multi-user parts: bearer auth, reuse and priority on submission, attempt history,
/// sweeps, `/me` and the admin endpoints.
fn add_users_quotas_sweeps(doc: &mut Value) {
    let auth = json!({
        "401": error_response("Missing, invalid or revoked token (code unauthorized)"),
        "403": error_response("Admins only (code forbidden), or a per-job quota (code quota_exceeded)"),
        "429": error_response("Per-token submission rate (code rate_limited) or a usage quota (code quota_exceeded)")
    });
    let paths = doc["paths"].as_object_mut().expect("paths");
    if let Some(post) = paths.get_mut("/jobs").and_then(|p| p.get_mut("post")) {
        let params = post["parameters"].as_array_mut().expect("parameters");
        params.push(json!({"name": "reuse", "in": "query", "schema": {"type": "boolean"},
            "description": "Return an identical earlier succeeded result at once (also header X-Grainflow-Reuse: true)"}));
        params.push(json!({"name": "priority", "in": "query", "schema": {"type": "integer"},
            "description": "Priority within the owner's queue, higher first (also header X-Grainflow-Priority)"}));
        params.push(json!({"name": "Idempotency-Key", "in": "header", "schema": {"type": "string", "maxLength": 200},
            "description": "Names this submission: a retry with the same key by the same owner answers 200 with the first job"}));
        let responses = post["responses"].as_object_mut().expect("responses");
        for (code, body) in auth.as_object().expect("object") {
            responses.insert(code.clone(), body.clone());
        }
        responses.insert("413".into(), error_response("Body too large or too many particles (scene_too_large)"));
        responses.insert(
            "200".into(),
            json!({"description": "The job an earlier submission with this Idempotency-Key made"}),
        );
        responses.insert("409".into(), error_response("The Idempotency-Key names a job of another scene"));
        responses.insert(
            "503".into(),
            error_response("Validation took longer than the server's limit (validation_timeout)"),
        );
    }
    paths.insert("/sweeps".into(), json!({
        "post": {"summary": "Create a sweep: one job per point of a grid or list over key paths",
                 "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SweepRequest"}}}},
                 "responses": {"201": json_response("The sweep", "SweepView"), "400": error_response("Bad grid or points"),
                               "413": error_response("Too many points or particles"), "422": error_response("Invalid point scenes; each in details"),
                               "403": auth["403"].clone(), "429": auth["429"].clone()}},
        "get": {"summary": "The caller's sweeps (an admin's: all), newest first, counts only",
                "responses": {"200": {"description": "Sweeps", "content": {"application/json": {"schema": {"type": "array", "items": {"$ref": "#/components/schemas/SweepView"}}}}}}}
    }));
    paths.insert("/sweeps/{id}".into(), json!({
        "get": {"summary": "A sweep's points, states and headline figures", "parameters": [id_param()],
                "responses": {"200": json_response("The sweep", "SweepView"), "404": error_response("No such sweep (or another user's)")}}
    }));
    paths.insert("/me".into(), json!({
        "get": {"summary": "The caller, their limits and current use", "responses": {"200": json_response("Caller", "MeView")}}
    }));
    paths.insert("/admin/users".into(), json!({
        "get": {"summary": "Users with quotas and use (admins)", "responses": {"200": {"description": "Users",
            "content": {"application/json": {"schema": {"type": "array", "items": {"$ref": "#/components/schemas/UserView"}}}}},
            "403": error_response("Admins only")}},
        "post": {"summary": "Add a user; the reply holds their token, shown once (admins)",
                 "requestBody": {"content": {"application/json": {"schema": {"type": "object", "properties": {"name": {"type": "string"}, "admin": {"type": "boolean"}}}}}},
                 "responses": {"201": {"description": "name, admin, token"}, "409": error_response("User exists")}}
    }));
    paths.insert("/admin/users/{name}/quota".into(), json!({
        "put": {"summary": "Replace a user's quota overrides (null = server default) (admins)",
                "parameters": [{"name": "name", "in": "path", "required": true, "schema": {"type": "string"}}],
                "requestBody": {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/Quota"}}}},
                "responses": {"200": json_response("The user", "UserView"), "404": error_response("No such user")}}
    }));
    paths.insert(
        "/admin/users/{name}/tokens".into(),
        json!({
            "post": {"summary": "A new token for a user, shown once (admins)",
                     "parameters": [{"name": "name", "in": "path", "required": true, "schema": {"type": "string"}}],
                     "responses": {"201": {"description": "name, token"}, "404": error_response("No such user")}}
        }),
    );
    let quota = json!({"type": "object", "properties": {
        "max_running": {"type": "integer", "nullable": true}, "max_queued": {"type": "integer", "nullable": true},
        "max_particles": {"type": "integer", "nullable": true}, "max_particle_steps": {"type": "integer", "nullable": true},
        "max_result_bytes": {"type": "integer", "nullable": true}}});
    let schemas = doc["components"]["schemas"].as_object_mut().expect("schemas");
    if let Some(props) = schemas.get_mut("JobView").and_then(|j| j["properties"].as_object_mut()) {
        props.insert("priority".into(), json!({"type": "integer"}));
        props.insert("reused_from".into(), json!({"type": "string", "nullable": true}));
        props.insert("sweep_id".into(), json!({"type": "string", "nullable": true}));
        props.insert("history".into(), json!({"type": "array", "items": {"$ref": "#/components/schemas/Attempt"}}));
    }
    schemas.insert("Attempt".into(), json!({"type": "object", "properties": {
        "attempt": {"type": "integer"}, "worker": {"type": "string"}, "started_at": {"type": "string", "format": "date-time"},
        "ended_at": {"type": "string", "format": "date-time", "nullable": true},
        "outcome": {"type": "string", "enum": ["running", "succeeded", "failed", "cancelled", "requeued", "lost"]}}}));
    schemas.insert("Quota".into(), quota.clone());
    schemas.insert(
        "UserView".into(),
        json!({"type": "object", "properties": {
        "name": {"type": "string"}, "admin": {"type": "boolean"}, "created_at": {"type": "string"},
        "overrides": quota.clone(), "effective": quota.clone(),
        "running": {"type": "integer"}, "queued": {"type": "integer"}, "result_bytes": {"type": "integer"}}}),
    );
    schemas.insert("MeView".into(), json!({"type": "object", "properties": {
        "name": {"type": "string"}, "admin": {"type": "boolean"}, "authenticated": {"type": "boolean"}, "effective": quota,
        "running": {"type": "integer"}, "queued": {"type": "integer"}, "result_bytes": {"type": "integer"}}}));
    schemas.insert("SweepRequest".into(), json!({"type": "object", "required": ["scene"], "properties": {
        "scene": {"type": "string", "description": "Base scene, TOML or JSON text"},
        "format": {"type": "string", "enum": ["toml", "json"]}, "name": {"type": "string"},
        "overrides": {"type": "array", "items": {"type": "string"}, "description": "key=value at every point"},
        "grid": {"type": "array", "items": {"type": "object", "properties": {"key": {"type": "string"}, "values": {"type": "array", "items": {}}}},
                 "description": "Every combination; the first axis varies slowest"},
        "points": {"type": "array", "items": {"type": "object", "additionalProperties": {}}, "description": "Or explicit points: key path to value"},
        "priority": {"type": "integer"}, "reuse": {"type": "boolean"}}}));
    schemas.insert("SweepView".into(), json!({"type": "object", "properties": {
        "id": {"type": "string"}, "name": {"type": "string"}, "owner": {"type": "string"}, "created_at": {"type": "string"},
        "keys": {"type": "array", "items": {"type": "string"}},
        "points": {"type": "array", "items": {"type": "object", "properties": {
            "index": {"type": "integer"}, "values": {"type": "object"}, "job_id": {"type": "string"},
            "state": {"$ref": "#/components/schemas/JobState"}, "reused_from": {"type": "string", "nullable": true},
            "error": {"type": "string", "nullable": true},
            "figures": {"type": "object", "properties": {"wall_time_s": {"type": "number", "nullable": true},
                "particle_steps_per_second": {"type": "number", "nullable": true}, "max_speed_m_s": {"type": "number", "nullable": true},
                "runout_m": {"type": "number", "nullable": true}, "particles": {"type": "integer", "nullable": true}}}}}},
        "counts": {"type": "object", "additionalProperties": {"type": "integer"}}, "done": {"type": "boolean"}}}));
    let components = doc["components"].as_object_mut().expect("components");
    components.insert("securitySchemes".into(), json!({"bearer": {"type": "http", "scheme": "bearer",
        "description": "A token from `grainflow-server admin user add`; `?token=` is accepted too (browser websockets). \
                        Not needed on a loopback server with no users."}}));
    doc["security"] = json!([{"bearer": []}]);
}
