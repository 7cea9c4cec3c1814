-- Issue 15, the lab server across hosts: the Slurm job an attempt runs as, and the
-- per-token submission buckets every API process shares.
ALTER TABLE jobs ADD COLUMN slurm_job_id TEXT;
ALTER TABLE job_attempts ADD COLUMN slurm_job_id TEXT;
CREATE TABLE rate_buckets (
    bucket TEXT PRIMARY KEY,
    tokens DOUBLE PRECISION NOT NULL,
    updated_ms BIGINT NOT NULL
);
