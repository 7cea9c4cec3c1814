//! The error body every failing request returns: `{"error": {"code", "message", "details"}}`.

use serde::{Deserialize, Serialize};

/// The whole error response body.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

/// A machine-readable code, a human message, and structured details (for a rejected scene:
/// the list of validation errors with key path, line, column and reason).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ErrorDetail {
    pub code: String,
    pub message: String,
    #[serde(default)]
    pub details: serde_json::Value,
}

impl ErrorBody {
    pub fn new(code: impl Into<String>, message: impl Into<String>) -> Self {
        Self { error: ErrorDetail { code: code.into(), message: message.into(), details: serde_json::Value::Null } }
    }

    pub fn with_details(mut self, details: serde_json::Value) -> Self {
        self.error.details = details;
        self
    }
}

/// One problem of a rejected scene, as listed in the `details` of a 422 `invalid_scene`
/// error: the dotted key path, where it is in the submitted text, and the reason.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ValidationIssue {
    /// Label of the scene text on the server (`request body`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_name: Option<String>,
    /// Dotted key path, e.g. `numerics.courant`; empty for a problem of the whole text.
    #[serde(default)]
    pub path: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<u32>,
    pub message: String,
}

impl ErrorBody {
    /// The validation problems of an `invalid_scene` error (empty for any other error).
    pub fn validation_issues(&self) -> Vec<ValidationIssue> {
        if self.error.code != "invalid_scene" {
            return Vec::new();
        }
        serde_json::from_value(self.error.details.clone()).unwrap_or_default()
    }
}
