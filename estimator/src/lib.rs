//! rigloop's estimator: identification signals, H1 FRF estimation, the regularised per-line
//! pseudo-inverse, the error metrics and the drive iteration. Pure library code, no IPC: the
//! same campaign runs in `rigloop solo`, in the estimator process and in tests. [`pipeline`] is
//! the estimator process (the IPC rig); [`summary`] and [`rundir`] are shared with the CLI.

pub mod campaign;
pub mod cmat;
pub mod frf;
pub mod inverse;
pub mod metrics;
pub mod pipeline;
pub mod rundir;
pub mod setup;
pub mod signals;
pub mod spectrum;
pub mod summary;

pub use campaign::{
    run_campaign, CampaignResult, CorrectionLaw, FixedFrfLaw, IterationRecord, Observer, Rig, RigError, Status,
};
pub use frf::FrfMatrix;
pub use inverse::InverseFrf;
pub use setup::{CampaignSetup, SetupError, Target};

/// Largest input or output count of the per-line algebra.
pub const MAX_CHANNELS: usize = rigloop_plant::model::MAX_CHANNELS;
