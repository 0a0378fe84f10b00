//! The campaign's checkpoint: everything a restarted estimator needs to go on exactly where the
//! last one stopped (`docs/reliability.md`): the identified FRF, the current drive and the step
//! towards the next one, the best drive and its response, the history, the divergence guards and
//! the law's own state ([`crate::CorrectionLaw::save_state`]). Taken after identification and
//! after every evaluated cycle, so a resumed campaign plays the same drives bit for bit.
//!
//! Format (all little-endian): the magic `RLCKPT04`, the body, and the CRC-32 (IEEE) of the body
//! as a 64-bit word. Every length in the body is checked against the campaign's own shape before anything is
//! allocated, so a corrupt or foreign file is an error, never a panic or a huge allocation.

use super::{Campaign, IterationRecord, Stage, Status};
use crate::frf::FrfMatrix;
use crate::law::LawPlanner;
use crate::setup::CampaignSetup;
use num_complex::Complex64;

const MAGIC: &[u8; 8] = b"RLCKPT04";

/// f64s encoded per write: large enough that a long cycle's arrays go out in few calls.
const F64_CHUNK: usize = 1024;

/// A checkpoint that cannot be restored: one sentence saying why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("campaign checkpoint: {0}")]
pub struct CheckpointError(pub String);

/// Streams the body to a sink, hashing it on the way, so a large checkpoint (the FRF of a long
/// cycle is hundreds of MB) is never held in memory a second time.
struct Writer<W: std::io::Write> {
    sink: W,
    hash: crc32fast::Hasher,
    error: Option<std::io::Error>,
}

impl<W: std::io::Write> Writer<W> {
    fn raw(&mut self, b: &[u8]) {
        if self.error.is_none() {
            if let Err(e) = self.sink.write_all(b) {
                self.error = Some(e);
            }
        }
    }
    fn put(&mut self, b: &[u8]) {
        self.hash.update(b);
        self.raw(b);
    }
    fn u64(&mut self, x: u64) {
        self.put(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.put(&x.to_le_bytes());
    }
    fn f64s(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        let mut buf = [0u8; 8 * F64_CHUNK];
        for chunk in xs.chunks(F64_CHUNK) {
            for (o, x) in buf.chunks_exact_mut(8).zip(chunk) {
                o.copy_from_slice(&x.to_le_bytes());
            }
            self.put(&buf[..8 * chunk.len()]);
        }
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.put(b);
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CheckpointError> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        let Some(end) = end else {
            return Err(CheckpointError(format!("truncated at byte {} reading {what}", self.at)));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// A length that must equal `expected` (checked before anything is allocated).
    fn len(&mut self, expected: usize, what: &str) -> Result<usize, CheckpointError> {
        let at = self.at;
        let n = self.u64(what)?;
        if n != expected as u64 {
            return Err(CheckpointError(format!("{what} at byte {at} has length {n}, the campaign needs {expected}")));
        }
        Ok(expected)
    }
    fn f64s_into(&mut self, out: &mut [f64], what: &str) -> Result<(), CheckpointError> {
        self.len(out.len(), what)?;
        let raw = self.take(out.len() * 8, what)?;
        for (o, c) in out.iter_mut().zip(raw.chunks_exact(8)) {
            *o = f64::from_le_bytes(c.try_into().expect("8 bytes"));
        }
        Ok(())
    }
    /// A length of at most `max` (checked before anything is allocated).
    fn bounded(&mut self, max: usize, what: &str) -> Result<usize, CheckpointError> {
        let at = self.at;
        let n = self.u64(what)?;
        if n > max as u64 || n > (self.bytes.len() - self.at) as u64 {
            return Err(CheckpointError(format!("{what} at byte {at} claims {n} entries, more than the file holds")));
        }
        Ok(n as usize)
    }
}

fn status_code(s: Status) -> u64 {
    match s {
        Status::Converged => 1,
        Status::MaxIterations => 2,
        Status::Diverged => 3,
        Status::Aborted => 4,
        Status::Interrupted => 5,
    }
}

fn status_of(c: u64) -> Option<Status> {
    Some(match c {
        1 => Status::Converged,
        2 => Status::MaxIterations,
        3 => Status::Diverged,
        4 => Status::Aborted,
        5 => Status::Interrupted,
        _ => return None,
    })
}

impl<'s> Campaign<'s> {
    /// Whether the campaign is past identification, so [`Campaign::checkpoint`] has something
    /// to save (before that, a restarted estimator simply identifies again).
    pub fn identified(&self) -> bool {
        self.frf.is_some() && !matches!(self.stage, Stage::Identify(_))
    }

    /// Whether there is a state to save: past identification and no play pending.
    pub fn checkpointable(&self) -> bool {
        self.identified() && self.pending.is_none()
    }

    /// The campaign's state between plays as bytes (see the module documentation); `None`
    /// during identification or with a play pending.
    pub fn checkpoint(&self) -> Option<Vec<u8>> {
        let mut out = Vec::new();
        match self.write_checkpoint(&mut out) {
            Ok(true) => Some(out),
            _ => None,
        }
    }

    /// Streams the checkpoint (the bytes of [`Campaign::checkpoint`]) into `sink`; `Ok(false)`,
    /// writing nothing, when there is nothing to save yet.
    pub fn write_checkpoint<W: std::io::Write>(&self, sink: W) -> std::io::Result<bool> {
        let Some(frf) = self.frf.as_ref().filter(|_| self.checkpointable()) else {
            return Ok(false);
        };
        let (n, n_in, n_out) = (self.setup.n, self.setup.n_in, self.setup.n_out);
        let mut w = Writer { sink, hash: crc32fast::Hasher::new(), error: None };
        w.raw(MAGIC);
        w.u64(n as u64);
        w.u64(n_in as u64);
        w.u64(n_out as u64);
        w.u64(match self.stage {
            Stage::Done(s) => status_code(s),
            _ => 0,
        });
        w.u64(self.k as u64);
        w.u64(self.accepted as u64);
        w.u64(self.best_iteration as u64);
        w.u64(self.growth_streak as u64);
        w.u64(self.correction_ns);
        w.u64(self.played[0]);
        w.u64(self.played[1]);
        for x in [self.best_crit, self.last_crit, self.gain, self.gain_used, frf.dt] {
            w.f64(x);
        }
        for v in [&self.drive, &self.step, &self.best_drive, &self.response, &self.best_response] {
            w.f64s(v);
        }
        w.u64(frf.h.len() as u64);
        for c in &frf.h {
            w.f64(c.re);
            w.f64(c.im);
        }
        w.f64s(&frf.coherence);
        w.u64(frf.active.len() as u64);
        for a in &frf.active {
            w.put(&[*a as u8]);
        }
        w.u64(self.history.len() as u64);
        for r in &self.history {
            w.u64(r.iteration as u64);
            w.f64(r.united_error_pct);
            w.f64(r.gain_used);
            w.u64(r.correction_ns);
            w.f64s(&r.error_pct);
            w.u64(r.acceptance_ns);
            match &r.acceptance {
                None => w.u64(0),
                Some(a) => {
                    w.u64(1);
                    for ch in &a.channels {
                        let f = &ch.figures;
                        w.u64(f.damage.len() as u64);
                        for d in &f.damage {
                            w.f64(d.slope);
                            w.f64(d.ratio);
                        }
                        for x in [
                            f.rms_error_percent,
                            f.psd_range[0],
                            f.psd_range[1],
                            f.psd_max_abs_error_db,
                            f.psd_worst_hz,
                            f.peak_ratio,
                            f.correlation.unwrap_or(f64::NAN),
                        ] {
                            w.f64(x);
                        }
                    }
                }
            }
        }
        w.bytes(&self.law.as_ref().map(|l| l.save_state()).unwrap_or_default());
        let hash = u64::from(w.hash.clone().finalize());
        w.raw(&hash.to_le_bytes());
        match w.error {
            Some(e) => Err(e),
            None => w.sink.flush().map(|_| true),
        }
    }

    /// A campaign on `setup` resumed from `bytes` (what [`Campaign::checkpoint`] returned for a
    /// campaign on the same setup and law): it plays exactly the drives the checkpointed one
    /// would have played next.
    pub fn resume(
        setup: &'s CampaignSetup,
        planner: LawPlanner,
        bytes: &[u8],
    ) -> Result<Campaign<'s>, CheckpointError> {
        if bytes.len() < 16 || &bytes[..8] != MAGIC {
            return Err(CheckpointError("not a rigloop checkpoint (bad magic)".into()));
        }
        let body = &bytes[8..bytes.len() - 8];
        let sum = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().expect("8 bytes"));
        if u64::from(crc32fast::hash(body)) != sum {
            return Err(CheckpointError("checksum mismatch: the file is corrupt".into()));
        }
        let mut r = Reader { bytes: body, at: 0 };
        let (n, n_in, n_out) = (setup.n, setup.n_in, setup.n_out);
        for (what, want) in [("samples", n), ("inputs", n_in), ("outputs", n_out)] {
            let got = r.u64(what)?;
            if got != want as u64 {
                return Err(CheckpointError(format!("it has {got} {what}, the campaign {want}")));
            }
        }
        let stage = match r.u64("stage")? {
            0 => Stage::Iterate,
            c => Stage::Done(status_of(c).ok_or_else(|| CheckpointError(format!("unknown stage {c}")))?),
        };
        let mut c = Campaign::new(setup, planner);
        c.release_identification();
        let max_it = setup.spec.iteration.max_iterations;
        let small = |x: u64, what: &str| -> Result<u32, CheckpointError> {
            u32::try_from(x)
                .ok()
                .filter(|v| *v <= max_it)
                .ok_or_else(|| CheckpointError(format!("{what} {x} is out of range")))
        };
        c.k = small(r.u64("cycle")?, "cycle")?;
        c.accepted = match r.u64("accepted")? {
            0 => false,
            1 => true,
            x => return Err(CheckpointError(format!("accepted flag {x} is neither 0 nor 1"))),
        };
        c.best_iteration = small(r.u64("best iteration")?, "best iteration")?;
        c.growth_streak = small(r.u64("growth streak")?, "growth streak")?;
        c.correction_ns = r.u64("correction time")?;
        c.played = [r.u64("identification samples played")?, r.u64("cycle samples played")?];
        c.best_crit = r.f64("best error")?;
        c.last_crit = r.f64("last error")?;
        c.gain = r.f64("gain")?;
        c.gain_used = r.f64("gain used")?;
        let dt = r.f64("dt")?;
        r.f64s_into(&mut c.drive, "drive")?;
        r.f64s_into(&mut c.step, "step")?;
        r.f64s_into(&mut c.best_drive, "best drive")?;
        r.f64s_into(&mut c.response, "response")?;
        r.f64s_into(&mut c.best_response, "best response")?;
        // the FRF is on the identification period's lines (the cycle's for a short drive)
        let id_n = setup.id_n;
        let lines = id_n / 2 + 1;
        let hn = r.len(lines * n_out * n_in, "FRF")?;
        let raw = r.take(hn * 16, "FRF")?;
        let h: Vec<Complex64> = raw
            .chunks_exact(16)
            .map(|b| {
                Complex64::new(
                    f64::from_le_bytes(b[..8].try_into().expect("8 bytes")),
                    f64::from_le_bytes(b[8..].try_into().expect("8 bytes")),
                )
            })
            .collect();
        let mut coherence = vec![0.0; hn];
        r.f64s_into(&mut coherence, "coherence")?;
        let an = r.len(lines, "active lines")?;
        let active: Vec<bool> = r.take(an, "active lines")?.iter().map(|b| *b != 0).collect();
        let frf = FrfMatrix { n_out, n_in, n: id_n, dt, h, coherence, active };
        let count = r.bounded(max_it as usize, "history")?;
        for _ in 0..count {
            let iteration = small(r.u64("history iteration")?, "history iteration")?;
            let united_error_pct = r.f64("history error")?;
            let gain_used = r.f64("history gain")?;
            let correction_ns = r.u64("history correction time")?;
            let mut error_pct = vec![0.0; n_out];
            r.f64s_into(&mut error_pct, "history errors")?;
            let acceptance_ns = r.u64("history acceptance time")?;
            let acceptance = match r.u64("history acceptance flag")? {
                0 => None,
                1 => Some(read_acceptance(&mut r, setup)?),
                x => return Err(CheckpointError(format!("acceptance flag {x} is neither 0 nor 1"))),
            };
            c.history.push(IterationRecord {
                iteration,
                error_pct,
                united_error_pct,
                gain_used,
                correction_ns,
                acceptance,
                acceptance_ns,
            });
        }
        let ln = r.bounded(body.len(), "law state")?;
        let law_state = r.take(ln, "law state")?;
        if r.at != body.len() {
            return Err(CheckpointError(format!("{} unexpected bytes at the end", body.len() - r.at)));
        }
        let mut law = c.plan_law(&frf);
        law.restore_state(law_state).map_err(|e| CheckpointError(e.to_string()))?;
        c.law = Some(law);
        c.frf = Some(frf);
        c.stage = stage;
        Ok(c)
    }
}

/// One cycle's acceptance figures as [`Campaign::checkpoint`] wrote them; the verdicts are
/// evaluated again from them with the setup's criteria.
fn read_acceptance(
    r: &mut Reader<'_>,
    setup: &CampaignSetup,
) -> Result<crate::acceptance::CycleAcceptance, CheckpointError> {
    let slopes = setup.acceptance.settings.slopes.len();
    let mut key = Vec::with_capacity(setup.n_out);
    for _ in 0..setup.n_out {
        let count = r.u64("acceptance slopes")?;
        if count != slopes as u64 {
            return Err(CheckpointError(format!("it has {count} damage slopes, the campaign {slopes}")));
        }
        let mut damage = Vec::with_capacity(slopes);
        for _ in 0..slopes {
            let slope = r.f64("acceptance slope")?;
            let ratio = r.f64("acceptance damage ratio")?;
            damage.push(rigloop_durability::SlopeRatio { slope, ratio });
        }
        let mut x = [0.0; 7];
        for v in &mut x {
            *v = r.f64("acceptance figure")?;
        }
        key.push(rigloop_durability::KeyFigures {
            rms_error_percent: x[0],
            damage,
            psd_range: [x[1], x[2]],
            psd_max_abs_error_db: x[3],
            psd_worst_hz: x[4],
            peak_ratio: x[5],
            correlation: (!x[6].is_nan()).then_some(x[6]),
        });
    }
    Ok(setup.acceptance.of_key_figures(key))
}
