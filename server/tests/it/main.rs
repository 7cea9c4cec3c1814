//! Integration tests of grainflow-server, built as one test binary. Every test binds port 0
//! and uses a fresh database (an SQLite file in a temporary directory, or a PostgreSQL
//! database created and dropped by the test).

mod common;
mod concurrency;
mod hosts;
mod lab;
mod lifecycle;
mod recovery;
mod results;
mod slurm;
mod submit;
mod workers;
