//! Frequency response identification: the excitation plan (SIMO, one input at a time, or MIMO,
//! all inputs with several realisations), and H1 estimation with coherence per line, the zero
//! frequency line included.

use crate::cmat;
use crate::signals::{band_lines, BandNoise, Chirp, Multisine, Pulse, Schroeder};
use crate::spectrum::{CycleFft, FftPlanner};
use num_complex::Complex64;
use rigloop_rig::{Phase, PlayRequest};
use rigloop_scenario::rng::{stream, Purpose};
use rigloop_scenario::scenario::{IdentMode, IdentificationSpec, SignalKind};

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// The FRF matrix `H` (n_out x n_in) and its coherence on every line of a cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfMatrix {
    /// Output channels.
    pub n_out: usize,
    /// Input channels.
    pub n_in: usize,
    /// Samples per cycle (lines = n/2 + 1).
    pub n: usize,
    /// Sample interval.
    pub dt: f64,
    /// `H` per line, row-major (output, input): index `(k * n_out + i) * n_in + j`.
    pub h: Vec<Complex64>,
    /// Coherence per line and (output, input), same indexing: the multiple coherence of the
    /// output over all identification plays and periods (for one input, the ordinary
    /// coherence), repeated across the inputs of the row.
    pub coherence: Vec<f64>,
    /// Lines that were excited, in band and coherent enough to invert.
    pub active: Vec<bool>,
}

impl FrfMatrix {
    /// Number of frequency lines.
    pub fn lines(&self) -> usize {
        self.n / 2 + 1
    }

    /// Frequency of line `k` in Hz.
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 / (self.n as f64 * self.dt)
    }

    /// `H` at line `k` (row-major n_out x n_in).
    pub fn at(&self, k: usize) -> &[Complex64] {
        let m = self.n_out * self.n_in;
        &self.h[k * m..(k + 1) * m]
    }

    /// Coherence at line `k` (row-major n_out x n_in).
    pub fn coherence_at(&self, k: usize) -> &[f64] {
        let m = self.n_out * self.n_in;
        &self.coherence[k * m..(k + 1) * m]
    }
}

/// The identification plays: their requests, and how to render each play's drive on demand (so
/// only the play being played is in memory, however long the cycle).
#[derive(Debug, Clone)]
pub struct IdentificationPlan {
    /// Samples per cycle.
    pub n: usize,
    /// Sample interval.
    pub dt: f64,
    /// Input channels.
    pub n_in: usize,
    /// SIMO or MIMO.
    pub mode: IdentMode,
    /// Lines to identify.
    pub band_lines: Vec<usize>,
    /// Minimum coherence for a line to be inverted.
    pub min_coherence: f64,
    /// The plays, in order.
    pub requests: Vec<PlayRequest>,
    spec: IdentificationSpec,
    seed: u64,
}

/// Builds the excitation plan for a cycle of `n` samples at `dt` on `n_in` inputs.
pub fn plan_identification(
    spec: &IdentificationSpec,
    n: usize,
    dt: f64,
    n_in: usize,
    settle_cycles: u32,
    seed: u64,
) -> IdentificationPlan {
    let nyq = 0.5 / dt;
    let band = spec.band.unwrap_or([0.0, nyq]);
    let lines = band_lines(n, dt, band, true);
    let plays = match spec.mode {
        IdentMode::Simo => n_in,
        IdentMode::Mimo => spec.realisations.unwrap_or(n_in as u32).max(1) as usize,
    };
    let requests = (0..plays as u32)
        .map(|cycle| PlayRequest {
            phase: Phase::Identification,
            cycle,
            lead_in: settle_cycles,
            measured: spec.periods,
        })
        .collect();
    IdentificationPlan {
        n,
        dt,
        n_in,
        mode: spec.mode,
        band_lines: lines,
        min_coherence: spec.min_coherence,
        requests,
        spec: spec.clone(),
        seed,
    }
}

impl IdentificationPlan {
    /// Renders the drive of play `index` (one cycle, inputs interleaved) into `drive`.
    pub fn render(&self, index: usize, fft: &mut CycleFft, drive: &mut [f64]) {
        let (n, dt, n_in) = (self.n, self.dt, self.n_in);
        let spec = &self.spec;
        let band = spec.band.unwrap_or([0.0, 0.5 / dt]);
        let with_dc = band[0] <= 0.0;
        let lines = &self.band_lines;
        let a = spec.amplitude;
        let offset = spec.dc_offset.unwrap_or(if with_dc { 0.05 * a } else { 0.0 });
        drive.iter_mut().for_each(|x| *x = 0.0);
        match spec.mode {
            IdentMode::Simo => {
                let j = index;
                let mut rng = stream(self.seed, Purpose::IdentSignal, j as u32, 0);
                let mut x = match spec.signal {
                    SignalKind::Schroeder => Schroeder { amplitude: a, lines: lines.clone() }.render(fft),
                    SignalKind::Multisine => Multisine { amplitude: a, lines: lines.clone() }.render(fft, &mut rng),
                    SignalKind::Random => BandNoise { amplitude: a, lines: lines.clone() }.render(fft, &mut rng),
                    SignalKind::Chirp => Chirp { amplitude: a, f0: band[0], f1: band[1] }.render(n, dt),
                    SignalKind::Pulse => Pulse { amplitude: a }.render(n),
                };
                // Multisines and noise carry a DC line of their own; a chirp needs an offset.
                if spec.signal == SignalKind::Chirp || spec.dc_offset.is_some() {
                    x.iter_mut().for_each(|v| *v += offset);
                }
                for (i, v) in x.iter().enumerate() {
                    drive[i * n_in + j] = *v;
                }
            }
            IdentMode::Mimo => {
                let r = index;
                let r_count = self.requests.len();
                let ac_lines: Vec<usize> = lines.iter().copied().filter(|&k| k != 0).collect();
                // Orthogonal random-phase design: input j's phases are drawn once and rotated by
                // 2 pi r j / R in realisation r, so the input cross-spectrum is well conditioned on
                // every line; DC goes to one input per realisation in turn.
                for j in 0..n_in {
                    let mut x = match spec.signal {
                        SignalKind::Random => {
                            let mut rng = stream(self.seed, Purpose::IdentSignal, r as u32 + 1, j as u32);
                            BandNoise { amplitude: a, lines: ac_lines.clone() }.render(fft, &mut rng)
                        }
                        _ => {
                            let mut rng = stream(self.seed, Purpose::IdentSignal, 0, j as u32);
                            let ms = Multisine { amplitude: a, lines: ac_lines.clone() };
                            let rot = 2.0 * std::f64::consts::PI * (r * j) as f64 / r_count as f64;
                            let phases: Vec<f64> = ms.phases(&mut rng).iter().map(|p| p + rot).collect();
                            ms.render_with_phases(fft, &phases)
                        }
                    };
                    if with_dc && r % n_in == j {
                        let dc = if offset != 0.0 { offset } else { 0.05 * a };
                        x.iter_mut().for_each(|v| *v += dc);
                    }
                    for (i, v) in x.iter().enumerate() {
                        drive[i * n_in + j] = *v;
                    }
                }
            }
        }
    }
}

/// The H1 estimate built up play by play: input auto- and cross-spectra and output powers are
/// accumulated as each identification play comes back, so no response is kept.
pub struct H1Accumulator {
    n: usize,
    n_in: usize,
    n_out: usize,
    fft: CycleFft,
    suu: Vec<Complex64>,
    syu: Vec<Complex64>,
    syy: Vec<f64>,
    uspec: Vec<Vec<Complex64>>,
    yspec: Vec<Vec<Complex64>>,
}

impl H1Accumulator {
    /// Empty accumulators for `plan` with `n_out` outputs, their FFT from `planner`.
    pub fn new(plan: &IdentificationPlan, n_out: usize, planner: &mut FftPlanner) -> H1Accumulator {
        let (n, n_in) = (plan.n, plan.n_in);
        let lines = n / 2 + 1;
        H1Accumulator {
            n,
            n_in,
            n_out,
            fft: CycleFft::planned(n, planner),
            suu: vec![ZERO; lines * n_in * n_in],
            syu: vec![ZERO; lines * n_out * n_in],
            syy: vec![0.0; lines * n_out],
            uspec: vec![vec![ZERO; lines]; n_in],
            yspec: vec![vec![ZERO; lines]; n_out],
        }
    }

    /// Adds one play: its drive (one cycle) and its `measured` periods of response.
    pub fn add(&mut self, request: &PlayRequest, drive: &[f64], response: &[f64]) {
        let (n, n_in, n_out) = (self.n, self.n_in, self.n_out);
        let lines = n / 2 + 1;
        for (j, u) in self.uspec.iter_mut().enumerate() {
            self.fft.forward_channel(drive, n_in, j, u);
        }
        for p in 0..request.measured as usize {
            let period = &response[p * n * n_out..(p + 1) * n * n_out];
            for (i, y) in self.yspec.iter_mut().enumerate() {
                self.fft.forward_channel(period, n_out, i, y);
            }
            for k in 0..lines {
                for a in 0..n_in {
                    for b in 0..n_in {
                        self.suu[(k * n_in + a) * n_in + b] += self.uspec[a][k] * self.uspec[b][k].conj();
                    }
                }
                for i in 0..n_out {
                    let y = self.yspec[i][k];
                    self.syy[k * n_out + i] += y.norm_sqr();
                    for j in 0..n_in {
                        self.syu[(k * n_out + i) * n_in + j] += y * self.uspec[j][k].conj();
                    }
                }
            }
        }
    }

    /// The FRF and coherence of everything added, on the plan's lines.
    pub fn finish(self, plan: &IdentificationPlan) -> FrfMatrix {
        let (n, n_in, n_out) = (self.n, self.n_in, self.n_out);
        let (suu, syu, syy) = (&self.suu, &self.syu, &self.syy);
        let lines = n / 2 + 1;
        let m = n_out * n_in;
        let mut h = vec![ZERO; lines * m];
        let mut coherence = vec![0.0; lines * m];
        let mut active = vec![false; lines];
        let mut in_band = vec![false; lines];
        for &k in &plan.band_lines {
            in_band[k] = true;
        }
        let max_power = (0..lines)
            .map(|k| (0..n_in).map(|j| suu[(k * n_in + j) * n_in + j].re).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max);
        let mut inv = vec![ZERO; n_in * n_in];
        let mut work = vec![ZERO; n_in * n_in];
        for k in 0..lines {
            if !in_band[k] {
                continue;
            }
            let suu_k = &suu[k * n_in * n_in..(k + 1) * n_in * n_in];
            // Every input must be excited on this line.
            let excited = (0..n_in).all(|j| suu_k[j * n_in + j].re > 1e-12 * max_power);
            if !excited {
                continue;
            }
            inv.copy_from_slice(suu_k);
            if !cmat::invert(&mut inv, n_in, &mut work) {
                continue;
            }
            let hk = &mut h[k * m..(k + 1) * m];
            for i in 0..n_out {
                for j in 0..n_in {
                    hk[i * n_in + j] = (0..n_in).map(|l| syu[(k * n_out + i) * n_in + l] * inv[l * n_in + j]).sum();
                }
            }
            let mut min_coh: f64 = 1.0;
            for i in 0..n_out {
                let yy = syy[k * n_out + i];
                // Multiple coherence of the output: (H Suy)_ii / Syy_ii; for one input the
                // ordinary coherence. Repeated across the inputs of the row.
                let explained: f64 =
                    (0..n_in).map(|j| (hk[i * n_in + j] * syu[(k * n_out + i) * n_in + j].conj()).re).sum();
                let g = if yy > 0.0 { (explained / yy).clamp(0.0, 1.0) } else { 0.0 };
                for j in 0..n_in {
                    coherence[k * m + i * n_in + j] = g;
                }
                min_coh = min_coh.min(g);
            }
            active[k] = min_coh >= plan.min_coherence && hk.iter().all(|x| x.re.is_finite() && x.im.is_finite());
        }
        FrfMatrix { n_out, n_in, n, dt: plan.dt, h, coherence, active }
    }
}

/// H1 estimate from the plan and the measured responses of all its plays (one per play:
/// `measured` periods of `n` samples with `n_out` channels interleaved, back to back).
pub fn estimate_h1(plan: &IdentificationPlan, responses: &[Vec<f64>], n_out: usize) -> FrfMatrix {
    let mut planner = FftPlanner::new();
    let mut acc = H1Accumulator::new(plan, n_out, &mut planner);
    let mut fft = CycleFft::planned(plan.n, &mut planner);
    let mut drive = vec![0.0; plan.n * plan.n_in];
    for (i, (req, resp)) in plan.requests.iter().zip(responses).enumerate() {
        plan.render(i, &mut fft, &mut drive);
        acc.add(req, &drive, resp);
    }
    acc.finish(plan)
}
