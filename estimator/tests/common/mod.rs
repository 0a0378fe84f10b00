//! Test helper: a scenario's campaign on the simulated rig, as `rigloop solo` sets it up (the
//! model from the scenario, the target simulated under the road force).

use rigloop_estimator::{
    road_force, run_campaign, CampaignResult, CampaignSetup, LawPlanner, NoObserver, Target, Truths,
};
use rigloop_plant::target::simulate_target;
use rigloop_plant::{Model, SimulatedRig, Simulator};
use rigloop_rig::{Phase, PlayRequest, Rig, RigError};
use rigloop_scenario::scenario::{CycleKind, Scenario};

/// The checked campaign and its simulated rig, or the first error as a sentence.
#[allow(dead_code)]
pub fn prepare(s: &Scenario) -> Result<(CampaignSetup, SimulatedRig), String> {
    prepare_with_truths(s).map(|(setup, rig, _)| (setup, rig))
}

/// [`prepare`], with the target's truths (clean target, true force) for the final report.
pub fn prepare_with_truths(s: &Scenario) -> Result<(CampaignSetup, SimulatedRig, Truths), String> {
    let model = Model::from_spec(&s.model).map_err(|e| e.to_string())?;
    rigloop_stability::check_step(&model, s.dt()).map_err(|e| e.to_string())?;
    let (n, dt) = (s.samples(), s.dt());
    let force = road_force(s, model.n_inputs(), n, dt).map_err(|e| e.to_string())?;
    let lead_in = if s.cycle == CycleKind::Periodic { s.settle_cycles } else { 0 };
    let t = simulate_target(&model, dt, lead_in, force, s.seed, s.target.noise.as_ref()).map_err(|e| e.to_string())?;
    let target = Target { values: t.values };
    let truths = Truths { clean: Some(t.clean), force: Some(t.force) };
    let inputs = model.inputs.iter().map(|i| i.name.clone()).collect();
    let outputs = model.outputs.iter().map(|o| o.name.clone()).collect();
    let setup = CampaignSetup::new(s, inputs, outputs, target).map_err(|e| e.to_string())?;
    Ok((setup, SimulatedRig::new(Simulator::new(&model, dt), t.sensor_noise), truths))
}

/// Runs `s` to its end in this process.
#[allow(dead_code)]
pub fn run(s: &Scenario) -> CampaignResult {
    let (setup, mut rig, truths) = prepare_with_truths(s).unwrap();
    let mut r = run_campaign(&setup, LawPlanner::from_spec(&s.iteration), &mut rig, &mut NoObserver).unwrap();
    r.judge(&setup, &truths);
    r
}

/// A rig that plays on the simulated rig and records every drive it is asked to play: the
/// largest |drive| per input over all plays, and each play's phase. It sees exactly what a real
/// actuator would be sent, so it proves limits, not the campaign's own account of them.
#[allow(dead_code)]
pub struct RecordingRig {
    /// The rig that really plays.
    pub inner: SimulatedRig,
    /// Inputs.
    pub n_in: usize,
    /// Largest |drive| seen per input, over every play (identification included).
    pub peak: Vec<f64>,
    /// Largest |drive| per input over identification plays only.
    pub ident_peak: Vec<f64>,
    /// The phase of every play, in order.
    pub phases: Vec<Phase>,
}

#[allow(dead_code)]
impl RecordingRig {
    /// Records around `inner`, a rig with `n_in` inputs.
    pub fn new(inner: SimulatedRig, n_in: usize) -> RecordingRig {
        RecordingRig { inner, n_in, peak: vec![0.0; n_in], ident_peak: vec![0.0; n_in], phases: Vec::new() }
    }
}

impl Rig for RecordingRig {
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        let ident = request.phase == Phase::Identification;
        for frame in drive.chunks_exact(self.n_in) {
            for (j, x) in frame.iter().enumerate() {
                // NaN must count as over any limit.
                let a = if x.is_nan() { f64::INFINITY } else { x.abs() };
                self.peak[j] = self.peak[j].max(a);
                if ident {
                    self.ident_peak[j] = self.ident_peak[j].max(a);
                }
            }
        }
        self.phases.push(request.phase);
        self.inner.play(request, drive, response)
    }
}

/// Runs `s` on a [`RecordingRig`]; returns the result and the rig.
#[allow(dead_code)]
pub fn run_recorded(s: &Scenario) -> (CampaignResult, RecordingRig) {
    let (setup, rig, truths) = prepare_with_truths(s).unwrap();
    let mut rig = RecordingRig::new(rig, setup.n_in);
    let mut r = run_campaign(&setup, LawPlanner::from_spec(&s.iteration), &mut rig, &mut NoObserver).unwrap();
    r.judge(&setup, &truths);
    (r, rig)
}
