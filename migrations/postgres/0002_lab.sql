-- The shared lab server (PostgreSQL): users and their tokens (SHA-256 hashes only), per-user
-- quota overrides (NULL = the server default), job priority, reuse, sweeps and the
-- history of attempts.
CREATE TABLE users (
    name                TEXT PRIMARY KEY NOT NULL,
    is_admin            BOOLEAN NOT NULL DEFAULT FALSE,
    created_at_ms       BIGINT NOT NULL,
    max_running         BIGINT,
    max_queued          BIGINT,
    max_particles       BIGINT,
    max_particle_steps  BIGINT,
    max_result_bytes    BIGINT
);
CREATE TABLE tokens (
    sha256         TEXT PRIMARY KEY NOT NULL,
    user_name      TEXT NOT NULL REFERENCES users (name) ON DELETE CASCADE,
    prefix         TEXT NOT NULL,
    created_at_ms  BIGINT NOT NULL,
    revoked_at_ms  BIGINT
);
CREATE TABLE sweeps (
    id             TEXT PRIMARY KEY NOT NULL,
    owner          TEXT NOT NULL,
    name           TEXT NOT NULL,
    keys_json      TEXT NOT NULL,
    created_at_ms  BIGINT NOT NULL
);
CREATE TABLE job_attempts (
    job_id         TEXT NOT NULL,
    attempt        BIGINT NOT NULL,
    worker         TEXT NOT NULL,
    lease_token    TEXT NOT NULL,
    started_at_ms  BIGINT NOT NULL,
    ended_at_ms    BIGINT,
    outcome        TEXT,
    PRIMARY KEY (job_id, lease_token)
);
ALTER TABLE jobs ADD COLUMN priority BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN solver_version TEXT NOT NULL DEFAULT '';
ALTER TABLE jobs ADD COLUMN reused_from TEXT;
ALTER TABLE jobs ADD COLUMN particles BIGINT;
ALTER TABLE jobs ADD COLUMN particle_steps BIGINT;
ALTER TABLE jobs ADD COLUMN sweep_id TEXT;
ALTER TABLE jobs ADD COLUMN sweep_index BIGINT;
ALTER TABLE jobs ADD COLUMN sweep_point_json TEXT;
CREATE INDEX jobs_owner_state ON jobs (owner, state);
CREATE INDEX jobs_reuse ON jobs (scene_sha256, solver_version, state);
CREATE INDEX jobs_sweep ON jobs (sweep_id, sweep_index);
