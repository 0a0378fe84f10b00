//! Fault injection specs (`rigloop run --inject SPEC`): which pipeline process to kill (SIGKILL)
//! or freeze (SIGSTOP), and at which point of the campaign. Plain data and its parser; the
//! firing lives in `rigloop-runtime` (`inject`), the recovery in the supervisor.
//!
//! Syntax: `kill-<process>@cycle=N[,block=M]` or `stall-<process>@cycle=N[,block=M]`, `<process>`
//! one of `plant`, `estimator`, `recorder`. `cycle=0` is identification and `block=M` the M-th
//! drive block (from 0) of the identification plays taken together; `cycle=N` (N >= 1) is drive
//! cycle N and `block=M` the M-th drive block of its play (lead-in repetitions included). Without
//! `block=` the fault fires at the first block of that cycle.

use std::fmt;

/// What happens to the target process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultAction {
    /// SIGKILL: the process dies at once (a crash).
    Kill,
    /// SIGSTOP: the process freezes (a hung rig controller); the supervisor must notice.
    Stall,
}

/// A pipeline process, by role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// `rigloop-plant`.
    Plant,
    /// `rigloop-estimator`.
    Estimator,
    /// `rigloop-recorder`.
    Recorder,
}

impl Role {
    /// Every role, in slot order (the heartbeat's and the supervisor's).
    pub const ALL: [Role; 3] = [Role::Plant, Role::Estimator, Role::Recorder];

    /// The role's name (`plant`, `estimator`, `recorder`: also its iceoryx2 node name).
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Estimator => "estimator",
            Role::Recorder => "recorder",
        }
    }

    /// The role's index in [`Role::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The role named `name`, if any.
    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

/// One `--inject` spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultSpec {
    /// Kill or stall.
    pub action: FaultAction,
    /// The process it hits.
    pub target: Role,
    /// 0: identification; N >= 1: drive cycle N.
    pub cycle: u32,
    /// The drive block of that cycle (see the module doc); `None`: its first block.
    pub block: Option<u32>,
}

impl FaultSpec {
    /// The block index the fault fires at (its first block without `block=`).
    pub fn block_index(&self) -> u32 {
        self.block.unwrap_or(0)
    }
}

/// Why a spec was refused; the message names the spec.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--inject {spec:?}: {reason} (expected kill-<process>@cycle=N[,block=M] or stall-<process>@cycle=N[,block=M], process plant, estimator or recorder)")]
pub struct FaultSpecError {
    /// The spec as given.
    pub spec: String,
    /// What is wrong with it.
    pub reason: String,
}

impl std::str::FromStr for FaultSpec {
    type Err = FaultSpecError;

    fn from_str(s: &str) -> Result<FaultSpec, FaultSpecError> {
        let err = |reason: String| FaultSpecError { spec: s.to_string(), reason };
        let (what, at) = s.split_once('@').ok_or_else(|| err("there is no '@' before the point".into()))?;
        let (action, process) =
            what.split_once('-').ok_or_else(|| err(format!("{what:?} is not kill-... or stall-...")))?;
        let action = match action {
            "kill" => FaultAction::Kill,
            "stall" => FaultAction::Stall,
            other => return Err(err(format!("the action {other:?} is not kill or stall"))),
        };
        let target = Role::from_name(process).ok_or_else(|| err(format!("{process:?} is not a pipeline process")))?;
        let (mut cycle, mut block) = (None, None);
        for part in at.split(',') {
            let (key, value) = part.split_once('=').ok_or_else(|| err(format!("{part:?} is not key=value")))?;
            let n: u32 =
                value.trim().parse().map_err(|_| err(format!("{key}={value:?} is not a non-negative integer")))?;
            let slot = match key.trim() {
                "cycle" => &mut cycle,
                "block" => &mut block,
                other => return Err(err(format!("unknown key {other:?} (cycle or block)"))),
            };
            if slot.replace(n).is_some() {
                return Err(err(format!("{} is given twice", key.trim())));
            }
        }
        let cycle = cycle.ok_or_else(|| err("cycle=N is missing".into()))?;
        Ok(FaultSpec { action, target, cycle, block })
    }
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let action = match self.action {
            FaultAction::Kill => "kill",
            FaultAction::Stall => "stall",
        };
        write!(f, "{action}-{}@cycle={}", self.target.as_str(), self.cycle)?;
        if let Some(b) = self.block {
            write!(f, ",block={b}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<FaultSpec, FaultSpecError> {
        s.parse()
    }

    #[test]
    fn valid_specs_parse_and_print_back() {
        let k = parse("kill-plant@cycle=3").unwrap();
        assert_eq!(k, FaultSpec { action: FaultAction::Kill, target: Role::Plant, cycle: 3, block: None });
        assert_eq!(k.block_index(), 0);
        let s = parse("stall-estimator@cycle=0,block=5").unwrap();
        assert_eq!(s, FaultSpec { action: FaultAction::Stall, target: Role::Estimator, cycle: 0, block: Some(5) });
        assert_eq!(parse("kill-recorder@block=2,cycle=1").unwrap().block, Some(2));
        for text in ["kill-plant@cycle=3", "stall-estimator@cycle=0,block=5", "kill-recorder@cycle=1,block=2"] {
            assert_eq!(parse(text).unwrap().to_string(), text);
        }
    }

    #[test]
    fn bad_specs_are_refused_naming_the_spec() {
        for (text, why) in [
            ("kill-plant", "no '@'"),
            ("kill@cycle=1", "is not kill-"),
            ("crash-plant@cycle=1", "action"),
            ("kill-supervisor@cycle=1", "not a pipeline process"),
            ("kill-plant@cycle=-1", "non-negative integer"),
            ("kill-plant@cycle=x", "non-negative integer"),
            ("kill-plant@block=2", "cycle=N is missing"),
            ("kill-plant@cycle=1,cycle=2", "given twice"),
            ("kill-plant@cycle=1,at=2", "unknown key"),
            ("kill-plant@cycle", "key=value"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(&format!("{text:?}")), "{e}");
            assert!(e.contains(why), "{text}: {e}");
        }
    }
}
