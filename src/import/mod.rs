//! Readers for the files labs actually record (Tracker, phyphox, Vernier,
//! PASCO, Arduino serial logs, any CSV with a column map), converted into a
//! dataset run (`runs/<name>.csv` in springid's format).

use serde::Serialize;
use std::collections::BTreeMap;

/// What `springid import` did.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ImportReport {
    /// Reader used (`tracker`, `phyphox`, `vernier`, `pasco`, `arduino`, `csv`).
    pub format: String,
    /// The file read.
    pub source: String,
    /// SHA-256 of the file read.
    pub source_sha256: String,
    /// Dataset folder written into.
    pub dataset: String,
    /// Run name.
    pub run: String,
    /// Columns written, each with the source column it came from and the
    /// conversion applied (e.g. "Angle (deg) x pi/180").
    pub columns: BTreeMap<String, String>,
    /// Rows written.
    pub samples: usize,
    /// Rows of the source skipped, each with line and reason.
    pub skipped: Vec<String>,
    /// What the reader noticed and did (e.g. times rebuilt from the frame interval).
    pub notes: Vec<String>,
    /// Files written.
    pub written: Vec<crate::schema::WrittenFile>,
}
