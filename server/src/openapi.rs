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
    json!({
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
            "/jobs/{id}/cancel": {
                "post": {"summary": "Cancel a queued or running job", "parameters": [id_param()],
                         "responses": {"200": json_response("The job after the request", "JobView"), "404": error_response("No such job")}}
            },
            "/jobs/{id}/stream": {
                "get": {
                    "summary": "Websocket of state, progress (JSON text) and snapshot frames (binary, layout GFFR v1)",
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
            "StreamMessage": {"type": "object", "description": "Tagged by `type`: state {job}, progress {progress}, final {job}",
                "properties": {"type": {"type": "string", "enum": ["state", "progress", "final"]}}},
            "ErrorBody": {"type": "object", "properties": {"error": {"type": "object", "properties": {
                "code": {"type": "string"}, "message": {"type": "string"}, "details": {}
            }}}}
        }}
    })
}
