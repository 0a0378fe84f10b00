//! Statistics records from the plant and the estimator to the recorder: rows of
//! [`RECORD_COLUMNS`] `f64` values (integers up to 2^53 are exact), batched into blocks of up to
//! [`RECORD_ROWS`] rows of one [`RecordKind`].

/// Rows per records block.
pub const RECORD_ROWS: usize = 256;
/// Values per row.
pub const RECORD_COLUMNS: usize = 4;

/// What a records block holds; each kind fixes the meaning of the row's four values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RecordKind {
    /// One row per drive block the plant processed:
    /// `[drive_latency_ns, compute_ns, lateness_ns (-1 in free mode), deadline_miss (0 or 1)]`.
    PlantBlock = 1,
    /// One row per response block the estimator received: `[response_latency_ns, 0, 0, 0]`.
    Response = 2,
    /// One row per iteration and output channel: `[iteration, channel index, error_pct, correction_ns]`.
    Convergence = 3,
}

impl RecordKind {
    /// The kind for its wire value.
    pub fn from_u32(v: u32) -> Option<RecordKind> {
        match v {
            1 => Some(RecordKind::PlantBlock),
            2 => Some(RecordKind::Response),
            3 => Some(RecordKind::Convergence),
            _ => None,
        }
    }
}
