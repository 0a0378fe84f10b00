//! What a soak runs, decided before it runs: the soak duration parsed from the command line and
//! the seeded random fault schedule of each campaign. Pure functions, so a schedule can be
//! reproduced from its seed and checked in tests.

use rigloop_launch::{FaultAction, FaultSpec, Role};
use rigloop_scenario::rng::SplitMix64;
use std::time::Duration;

/// Parses a soak duration such as `90s`, `10m`, `1h`, `1h30m` or `45` (seconds): one or more
/// whole numbers each followed by `h`, `m` or `s` (a bare number is seconds). Zero is refused.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let bad =
        || format!("--duration '{text}' is not a duration like 90s, 10m or 1h (a positive whole number of h, m or s)");
    let t = text.trim();
    if t.is_empty() {
        return Err(bad());
    }
    if t.bytes().all(|b| b.is_ascii_digit()) {
        let s: u64 = t.parse().map_err(|_| bad())?;
        return if s == 0 { Err(bad()) } else { Ok(Duration::from_secs(s)) };
    }
    let mut total: u64 = 0;
    let mut number = String::new();
    let mut last_unit = u64::MAX;
    for c in t.chars() {
        if c.is_ascii_digit() {
            number.push(c);
            continue;
        }
        let unit = match c {
            'h' => 3600,
            'm' => 60,
            's' => 1,
            _ => return Err(bad()),
        };
        // units must come once each, largest first (`1h30m`, not `30m1h` or `1m1m`)
        if number.is_empty() || unit >= last_unit {
            return Err(bad());
        }
        last_unit = unit;
        let n: u64 = number.parse().map_err(|_| bad())?;
        total = n.checked_mul(unit).and_then(|v| total.checked_add(v)).ok_or_else(bad)?;
        number.clear();
    }
    if !number.is_empty() || total == 0 {
        return Err(bad());
    }
    Ok(Duration::from_secs(total))
}

/// What a random fault does: SIGKILL (a crash) or SIGSTOP (a frozen process), drawn in this order.
const FAULT_ACTIONS: [FaultAction; 2] = [FaultAction::Kill, FaultAction::Stall];

/// The faults of campaign `index` of a soak seeded with `seed`: 0, 1 or 2 faults (equally
/// likely), each a random kind and process at a random point inside the campaign, cycles
/// `0..=cycles` (0 = identification; `cycles` the number of drive cycles the fault-free campaign
/// plays) and blocks `0..blocks_per_cycle`. No two faults of a campaign hit the same process at
/// the same point. Depends only on its arguments.
pub fn fault_schedule(seed: u64, index: u64, cycles: u32, blocks_per_cycle: u32) -> Vec<FaultSpec> {
    let mut rng = SplitMix64(seed ^ index.wrapping_mul(0xd6e8_feb8_6659_fd93));
    // discard one output so that seed 0, index 0 does not start from the all-zero state
    rng.next_u64();
    let n = rng.below(3) as usize;
    let mut faults: Vec<FaultSpec> = Vec::with_capacity(n);
    while faults.len() < n {
        let f = FaultSpec {
            action: FAULT_ACTIONS[rng.below(FAULT_ACTIONS.len() as u64) as usize],
            target: Role::ALL[rng.below(Role::ALL.len() as u64) as usize],
            cycle: rng.below(u64::from(cycles) + 1) as u32,
            block: Some(rng.below(u64::from(blocks_per_cycle.max(1))) as u32),
        };
        if !faults.iter().any(|g| g.target == f.target && g.cycle == f.cycle && g.block == f.block) {
            faults.push(f);
        }
    }
    faults
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration("90s"), Ok(Duration::from_secs(90)));
        assert_eq!(parse_duration("10m"), Ok(Duration::from_secs(600)));
        assert_eq!(parse_duration("1h"), Ok(Duration::from_secs(3600)));
        assert_eq!(parse_duration("1h30m"), Ok(Duration::from_secs(5400)));
        assert_eq!(parse_duration(" 45 "), Ok(Duration::from_secs(45)));
        for bad in ["", "0s", "0", "5x", "m", "1.5h", "-1s", "30m1h", "1m1m", "10 m", "99999999999999999999h"] {
            let e = parse_duration(bad).unwrap_err();
            assert!(e.contains("--duration"), "{bad}: {e}");
        }
    }

    #[test]
    fn schedule_is_reproducible_and_inside_the_campaign() {
        let mut counts = [0usize; 3];
        for i in 0..300 {
            let a = fault_schedule(7, i, 5, 4);
            assert_eq!(a, fault_schedule(7, i, 5, 4));
            assert!(a.len() <= 2);
            counts[a.len()] += 1;
            for f in &a {
                assert!(f.cycle <= 5 && f.block_index() < 4 && f.block.is_some(), "{f:?}");
                // the `--inject` argument it becomes parses back to the same fault
                assert_eq!(f.to_string().parse::<FaultSpec>().as_ref(), Ok(f));
            }
        }
        // every count of faults occurs, and another seed gives another schedule
        assert!(counts.iter().all(|&c| c > 50), "{counts:?}");
        assert!((0..50).any(|i| fault_schedule(7, i, 5, 4) != fault_schedule(8, i, 5, 4)));
    }
}
