//! Test helper: a scenario's campaign on the simulated rig, as `rigloop solo` sets it up (the
//! model from the scenario, the target simulated under the road force).

use rigloop_estimator::{road_force, run_campaign, CampaignResult, CampaignSetup, LawPlanner, NoObserver, Target};
use rigloop_plant::target::simulate_target;
use rigloop_plant::{Model, SimulatedRig, Simulator};
use rigloop_scenario::scenario::{CycleKind, Scenario};

/// The checked campaign and its simulated rig, or the first error as a sentence.
pub fn prepare(s: &Scenario) -> Result<(CampaignSetup, SimulatedRig), String> {
    let model = Model::from_spec(&s.model).map_err(|e| e.to_string())?;
    rigloop_plant::stability::check_step(&model, s.dt()).map_err(|e| e.to_string())?;
    let (n, dt) = (s.samples(), s.dt());
    let force = road_force(s, model.n_inputs(), n, dt).map_err(|e| e.to_string())?;
    let lead_in = if s.cycle == CycleKind::Periodic { s.settle_cycles } else { 0 };
    let t = simulate_target(&model, dt, lead_in, force, s.seed, s.target.noise.as_ref()).map_err(|e| e.to_string())?;
    let target = Target { values: t.values, clean: Some(t.clean), force: Some(t.force) };
    let inputs = model.inputs.iter().map(|i| i.name.clone()).collect();
    let outputs = model.outputs.iter().map(|o| o.name.clone()).collect();
    let setup = CampaignSetup::new(s, inputs, outputs, target).map_err(|e| e.to_string())?;
    Ok((setup, SimulatedRig::new(Simulator::new(&model, dt), t.sensor_noise)))
}

/// Runs `s` to its end in this process.
#[allow(dead_code)]
pub fn run(s: &Scenario) -> CampaignResult {
    let (setup, mut rig) = prepare(s).unwrap();
    run_campaign(&setup, LawPlanner::from_spec(&s.iteration), &mut rig, &mut NoObserver).unwrap()
}
