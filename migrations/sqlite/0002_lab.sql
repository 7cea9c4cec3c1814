-- The shared lab server (SQLite): users and their tokens (SHA-256 hashes only), per-user
-- quota overrides (NULL = the server default), job priority, reuse, sweeps and the
-- history of attempts.
CREATE TABLE users (
    name                TEXT PRIMARY KEY NOT NULL,
    is_admin            BOOLEAN NOT NULL DEFAULT FALSE,
    created_at_ms       INTEGER NOT NULL,
    max_running         INTEGER,
    max_queued          INTEGER,
    max_particles       INTEGER,
    max_particle_steps  INTEGER,
    max_result_bytes    INTEGER
);
CREATE TABLE tokens (
    sha256         TEXT PRIMARY KEY NOT NULL,
    user_name      TEXT NOT NULL REFERENCES users (name) ON DELETE CASCADE,
    prefix         TEXT NOT NULL,
    created_at_ms  INTEGER NOT NULL,
    revoked_at_ms  INTEGER
);
CREATE TABLE sweeps (
    id             TEXT PRIMARY KEY NOT NULL,
    owner          TEXT NOT NULL,
    name           TEXT NOT NULL,
    keys_json      TEXT NOT NULL,
    created_at_ms  INTEGER NOT NULL
);
CREATE TABLE job_attempts (
    job_id         TEXT NOT NULL,
    attempt        INTEGER NOT NULL,
    worker         TEXT NOT NULL,
    lease_token    TEXT NOT NULL,
    started_at_ms  INTEGER NOT NULL,
    ended_at_ms    INTEGER,
    outcome        TEXT,
    PRIMARY KEY (job_id, lease_token)
);
ALTER TABLE jobs ADD COLUMN priority INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN solver_version TEXT NOT NULL DEFAULT '';
ALTER TABLE jobs ADD COLUMN reused_from TEXT;
ALTER TABLE jobs ADD COLUMN particles INTEGER;
ALTER TABLE jobs ADD COLUMN particle_steps INTEGER;
ALTER TABLE jobs ADD COLUMN sweep_id TEXT;
ALTER TABLE jobs ADD COLUMN sweep_index INTEGER;
ALTER TABLE jobs ADD COLUMN sweep_point_json TEXT;
CREATE INDEX jobs_owner_state ON jobs (owner, state);
CREATE INDEX jobs_reuse ON jobs (scene_sha256, solver_version, state);
CREATE INDEX jobs_sweep ON jobs (sweep_id, sweep_index);
