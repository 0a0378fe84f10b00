//! The result object of DESIGN section 4 (contract); defined in the estimator crate so that the
//! estimator process can build it too, re-exported here for the orchestrator.

pub use rigloop_estimator::summary::*;
