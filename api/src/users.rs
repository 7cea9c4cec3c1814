//! Users and quotas: per-user limits, the admin's view of a user, and `GET /me`.

use serde::{Deserialize, Serialize};

/// Per-user limits; `null` in an update means the server default.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct QuotaView {
    pub max_running: Option<i64>,
    pub max_queued: Option<i64>,
    pub max_particles: Option<i64>,
    pub max_particle_steps: Option<i64>,
    pub max_result_bytes: Option<i64>,
}

/// A user as an admin sees it: overrides, effective limits and current use.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct UserView {
    pub name: String,
    pub admin: bool,
    pub created_at: String,
    /// Per-user overrides (`null` = default).
    pub overrides: QuotaView,
    /// The limits in force.
    pub effective: QuotaView,
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}

/// `GET /me`: who the token belongs to, and their limits and use.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MeView {
    pub name: String,
    pub admin: bool,
    /// False on an open local server (no users, loopback).
    pub authenticated: bool,
    pub effective: QuotaView,
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}
