//! Firing `rigloop run --inject` faults at an exact point of the campaign.
//!
//! The estimator fires every spec: it is the one process that knows where the campaign is
//! before each drive block goes out. Before it sends the block a spec names, it leaves a marker
//! `pipeline/fault-<i>.fired` (the spec's index, the point and `CLOCK_MONOTONIC` at firing) and
//! then sends the target SIGKILL or SIGSTOP (itself with `raise`, a peer by the pid of its
//! iceoryx2 node). A spec whose marker exists is never fired again, so each fires exactly once
//! per run even though the processes are restarted from the checkpoint and replay the
//! interrupted cycle. The supervisor reads the markers to tell injected faults from real ones.

use crate::{monotonic_ns, RunIpc};
use rigloop_launch::{FaultAction, FaultSpec, Role};
use rigloop_rig::{Phase, PlayRequest};
use std::path::{Path, PathBuf};

/// The marker of spec `index` in `run_dir`.
pub fn marker_path(run_dir: &Path, index: usize) -> PathBuf {
    run_dir.join("pipeline").join(format!("fault-{index}.fired"))
}

/// A spec that fired, as its marker says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fired {
    /// The spec's index on the command line.
    pub index: usize,
    /// The cycle it fired in (0: identification).
    pub cycle: u32,
    /// The drive block of that cycle.
    pub block: u32,
    /// `CLOCK_MONOTONIC` when it fired, ns.
    pub at_ns: u64,
}

/// The markers of specs `0..count` present in `run_dir`.
pub fn fired(run_dir: &Path, count: usize) -> Vec<Fired> {
    (0..count)
        .filter_map(|index| {
            let text = std::fs::read_to_string(marker_path(run_dir, index)).ok()?;
            let mut v = text.split_whitespace().map(|w| w.parse::<u64>().ok());
            let (cycle, block, at_ns) = (v.next()??, v.next()??, v.next()??);
            Some(Fired { index, cycle: cycle as u32, block: block as u32, at_ns })
        })
        .collect()
}

/// Removes the markers of specs `0..count`: a new `rigloop run` starts with none fired.
pub fn clear(run_dir: &Path, count: usize) {
    for index in 0..count {
        let _ = std::fs::remove_file(marker_path(run_dir, index));
    }
}

/// Where a spec fires: `(phase, cycle)` of its plays, and the block counted from the first drive
/// block sent for them.
fn key_of_spec(spec: &FaultSpec) -> (u32, u32) {
    if spec.cycle == 0 {
        (Phase::Identification as u32, 0)
    } else {
        (Phase::Iteration as u32, spec.cycle)
    }
}

fn key_of_request(request: &PlayRequest) -> (u32, u32) {
    match request.phase {
        // every identification play counts as "cycle 0"
        Phase::Identification => (Phase::Identification as u32, 0),
        phase => (phase as u32, request.cycle),
    }
}

/// The armed specs of this process and where the campaign is.
#[derive(Debug)]
pub struct Injector {
    run_dir: PathBuf,
    pending: Vec<(usize, FaultSpec)>,
    key: (u32, u32),
    count: u32,
}

impl Injector {
    /// Arms `specs` (command-line order) except those whose marker is already in `run_dir`.
    pub fn arm(run_dir: &Path, specs: &[FaultSpec]) -> Injector {
        let pending = specs.iter().copied().enumerate().filter(|(i, _)| !marker_path(run_dir, *i).exists()).collect();
        Injector { run_dir: run_dir.to_path_buf(), pending, key: (u32::MAX, u32::MAX), count: 0 }
    }

    /// Called before each drive block is sent: fires the first pending spec that names this
    /// block (another one naming the same block fires when the block is played again after the
    /// restart, so "kill on every restart" is several equal specs). `run` finds the target
    /// peer's pid. Cheap when nothing is pending (no allocation).
    pub fn before_block(&mut self, run: &RunIpc, request: &PlayRequest) {
        if self.pending.is_empty() {
            return;
        }
        let key = key_of_request(request);
        if key != self.key {
            self.key = key;
            self.count = 0;
        }
        let block = self.count;
        self.count = self.count.saturating_add(1);
        if let Some(pos) = self.pending.iter().position(|(_, s)| key_of_spec(s) == key && s.block_index() == block) {
            let (index, spec) = self.pending.remove(pos);
            self.fire(run, index, &spec, block);
        }
    }

    fn fire(&self, run: &RunIpc, index: usize, spec: &FaultSpec, block: u32) {
        let sig = match spec.action {
            FaultAction::Kill => libc::SIGKILL,
            FaultAction::Stall => libc::SIGSTOP,
        };
        let marker = marker_path(&self.run_dir, index);
        let text = format!("{} {block} {}\n", spec.cycle, monotonic_ns());
        if let Err(e) = std::fs::write(&marker, text) {
            eprintln!("rigloop-estimator: --inject {spec} not fired: {}: {e}", marker.display());
            return;
        }
        if spec.target == Role::Estimator {
            // SAFETY: raise has no memory-safety preconditions.
            unsafe {
                libc::raise(sig);
            }
            return;
        }
        let peer = run.alive_peers().ok().and_then(|p| p.into_iter().find(|p| p.name == spec.target.as_str()));
        // SAFETY: kill has no memory-safety preconditions; the pid is the target's node's.
        let sent = peer.is_some_and(|p| p.pid > 0 && unsafe { libc::kill(p.pid, sig) } == 0);
        if !sent {
            let _ = std::fs::remove_file(&marker);
            eprintln!(
                "rigloop-estimator: --inject {spec} not fired: the {} process was not found",
                spec.target.as_str()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markers_round_trip_and_disarm_their_spec() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("pipeline")).unwrap();
        std::fs::write(marker_path(dir.path(), 1), "2 3 99\n").unwrap();
        assert_eq!(fired(dir.path(), 3), vec![Fired { index: 1, cycle: 2, block: 3, at_ns: 99 }]);
        let specs: Vec<FaultSpec> =
            ["kill-plant@cycle=1", "kill-plant@cycle=2,block=3"].iter().map(|s| s.parse().unwrap()).collect();
        let armed = Injector::arm(dir.path(), &specs);
        assert_eq!(armed.pending.len(), 1);
        assert_eq!(armed.pending[0].0, 0);
        clear(dir.path(), 3);
        assert!(fired(dir.path(), 3).is_empty());
    }

    #[test]
    fn identification_plays_count_as_cycle_zero() {
        let id = PlayRequest { phase: Phase::Identification, cycle: 3, lead_in: 0, measured: 1 };
        let it = PlayRequest { phase: Phase::Iteration, cycle: 3, lead_in: 0, measured: 1 };
        assert_eq!(key_of_request(&id), key_of_spec(&"kill-plant@cycle=0".parse().unwrap()));
        assert_eq!(key_of_request(&it), key_of_spec(&"kill-plant@cycle=3".parse().unwrap()));
        assert_ne!(key_of_request(&id), key_of_request(&it));
    }
}
