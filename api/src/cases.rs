//! The example scenes the server ships (`GET /cases`, `GET /cases/{name}`).

use serde::{Deserialize, Serialize};

/// One shipped scene, without its text.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CaseInfo {
    /// Name to fetch it by, e.g. `column_collapse` or `hard/jet`.
    pub name: String,
    /// The first comment line of the file.
    pub summary: String,
    pub size_bytes: u64,
}

/// `GET /cases`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CaseList {
    pub cases: Vec<CaseInfo>,
}
