-- The job table of the grainflow service (SQLite). Times are Unix milliseconds.
CREATE TABLE jobs (
    id                TEXT PRIMARY KEY NOT NULL,
    owner             TEXT NOT NULL,
    scene_name        TEXT NOT NULL,
    scene_sha256      TEXT NOT NULL,
    scene_json        TEXT NOT NULL,
    state             TEXT NOT NULL CHECK (state IN ('queued', 'running', 'cancelling', 'succeeded', 'failed', 'cancelled')),
    submitted_at_ms   INTEGER NOT NULL,
    started_at_ms     INTEGER,
    finished_at_ms    INTEGER,
    attempts          INTEGER NOT NULL DEFAULT 0,
    max_attempts      INTEGER NOT NULL,
    lease_token       TEXT,
    lease_expires_ms  INTEGER,
    worker            TEXT,
    progress_time_s   REAL NOT NULL DEFAULT 0,
    progress_step     INTEGER NOT NULL DEFAULT 0,
    progress_fraction REAL NOT NULL DEFAULT 0,
    error             TEXT,
    diagnosis_json    TEXT,
    result_dir        TEXT,
    result_bytes      INTEGER
);
CREATE INDEX jobs_state_submitted ON jobs (state, submitted_at_ms);
CREATE INDEX jobs_submitted ON jobs (submitted_at_ms DESC, id DESC);
