//! rigloop's estimator: identification signals (`signals`), whole-cycle FFTs (`spectrum`), H1
//! FRF estimation (`frf`), the regularised per-line pseudo-inverse (`inverse`, with the small
//! dense algebra of `cmat`; `packed_inverse` lays it out for the per-cycle product, `framed`
//! applies it frame by frame to a drive longer than the identification period), the error
//! metric (`metrics`), the correction laws (`law`) and the campaign itself (`campaign`), checked
//! by `setup`; `record` turns its results into run-directory data. Pure library code: no IPC,
//! no files, no knowledge of the rig's model; the same campaign runs in `rigloop solo`, in the
//! estimator process and in tests.

pub mod acceptance;
pub mod campaign;
pub mod cmat;
pub mod dense;
pub mod force_bands;
pub mod framed;
pub mod frf;
pub mod inverse;
pub mod law;
pub mod metrics;
pub mod packed_inverse;
pub mod record;
pub mod setup;
pub mod signals;
pub mod spectrum;

pub use campaign::{
    run_campaign, stagnated, taper_weights, Campaign, CampaignResult, CheckpointError, Event, FinalAcceptance,
    IterationRecord, NoObserver, Observer, Play, RigTime, Stagnation, Start, StartError, Status,
};
pub use frf::FrfMatrix;
pub use inverse::InverseFrf;
pub use law::{CorrectionLaw, FixedFrfLaw, LawPlanner, PlayedCycle};
pub use setup::{limit_excess, road_force, CampaignSetup, CampaignSpec, DriveAbort, SetupError, Target, Truths};

/// Largest input or output count of the per-line algebra.
pub const MAX_CHANNELS: usize = 16;
