//! The offset between the two hosts' monotonic clocks, estimated NTP-style: the workstation
//! asks the rig host for its clock a few times; for each round trip (`t1` sent, `t2` the rig
//! host's reading, `t3` received) the offset is `t2 - (t1 + t3) / 2`, right to within half the
//! round trip. The estimate is the one of the shortest round trip.

/// One round trip of the clock exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClockSample {
    /// Workstation clock when the request left, ns.
    pub t1: u64,
    /// Rig host clock when it answered, ns.
    pub t2: u64,
    /// Workstation clock when the answer came back, ns.
    pub t3: u64,
}

/// The estimated offset (`rig clock - workstation clock`) and its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClockOffset {
    /// Offset in ns.
    pub offset_ns: i64,
    /// Half the shortest round trip, ns.
    pub uncertainty_ns: u64,
    /// Round trips used.
    pub samples: u32,
}

impl ClockOffset {
    /// Converts a rig-host clock reading to the workstation clock.
    pub fn to_local(&self, remote_ns: u64) -> i128 {
        remote_ns as i128 - self.offset_ns as i128
    }
}

/// The estimate from `samples` (None when there are none or none is well ordered).
pub fn estimate(samples: &[ClockSample]) -> Option<ClockOffset> {
    let best = samples.iter().filter(|s| s.t3 >= s.t1).min_by_key(|s| s.t3 - s.t1)?;
    let mid = (best.t1 as i128 + best.t3 as i128) / 2;
    Some(ClockOffset {
        offset_ns: (best.t2 as i128 - mid) as i64,
        uncertainty_ns: (best.t3 - best.t1) / 2,
        samples: samples.len() as u32,
    })
}

/// One-way latency in ns from a send time on one clock to a receive time on the other, both
/// expressed on the workstation clock; clamped at 0 (an offset error can make it negative).
pub fn one_way_ns(sent_local: i128, received_local: i128) -> u64 {
    (received_local - sent_local).clamp(0, u64::MAX as i128) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shortest_round_trip_gives_the_offset() {
        // rig clock = local + 1_000_000; symmetric 10 µs legs in the best sample
        let samples = [
            ClockSample { t1: 0, t2: 1_000_000 + 50_000, t3: 60_000 },
            ClockSample { t1: 100_000, t2: 1_000_000 + 110_000, t3: 120_000 },
            ClockSample { t1: 200_000, t2: 1_000_000 + 290_000, t3: 300_000 },
        ];
        let o = estimate(&samples).unwrap();
        assert_eq!(o.offset_ns, 1_000_000);
        assert_eq!(o.uncertainty_ns, 10_000);
        assert_eq!(o.samples, 3);
        assert_eq!(o.to_local(1_000_500), 500);
    }

    #[test]
    fn a_negative_offset_and_no_samples() {
        let o = estimate(&[ClockSample { t1: 5_000_000, t2: 1_000, t3: 5_000_100 }]).unwrap();
        assert_eq!(o.offset_ns, 1_000 - 5_000_050);
        assert!(estimate(&[]).is_none());
        assert_eq!(one_way_ns(10, 5), 0);
        assert_eq!(one_way_ns(5, 10), 5);
    }
}
