//! From a loaded scenario to a campaign ready to run: the model built and its step checked, the
//! target simulated under the road force (or the measured one taken as it is), the campaign set
//! up, and what the pipeline processes are handed. The same for `solo`, `run` and `thesis`.

use crate::error::CliError;
use crate::load::Loaded;
use rigloop_estimator::{road_force, CampaignSetup, Start, Target, Truths};
use rigloop_plant::target::simulate_target;
use rigloop_plant::{Model, SensorNoise, SimulatedRig, Simulator};
use rigloop_rundir::{ChannelLabel, Channels, Handover, TargetChannels};
use rigloop_scenario::scenario::{Scenario, TargetSource};

/// A campaign ready to run, with the rig model it runs on.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The whole scenario as resolved (`dt` and `samples` set): the rig's and the report's.
    pub scenario: Scenario,
    /// The checked campaign (the scenario's campaign part: no model).
    pub setup: CampaignSetup,
    /// A simulated target's truths, for the final report only.
    pub truths: Truths,
    /// The rig's model (the simulated rig and the plant process build it).
    pub model: Model,
    /// The rig's channel names and units.
    pub channels: Channels,
    /// The noise the rig's sensors add (`noise.on = "all"`).
    pub sensor_noise: Option<SensorNoise>,
    /// How a measured target's columns were matched to the outputs.
    pub target_channels: Option<TargetChannels>,
    /// What the loader did not apply as written.
    pub warnings: Vec<String>,
    /// What the campaign starts from (`--from`; nothing by default).
    pub start: Start,
}

impl Prepared {
    /// A fresh simulated rig (with its sensor noise); only an FMU plant can fail here (exit 3:
    /// it instantiated when it was validated).
    pub fn rig(&self) -> Result<SimulatedRig, CliError> {
        let sim = Simulator::try_new(&self.model, self.setup.dt).map_err(CliError::runtime)?;
        Ok(SimulatedRig::new(sim, self.sensor_noise.clone()))
    }

    /// What the supervisor hands to the pipeline processes.
    pub fn handover(&self) -> Handover {
        rigloop_estimator::record::handover(
            self.channels.clone(),
            &self.setup.target,
            &self.truths,
            self.sensor_noise.as_ref().map(|n| n.sigma.clone()),
        )
    }

    /// Takes the start `--from` asks for (checked against this campaign), noting it among the
    /// warnings so the summary says what the campaign did not do itself.
    pub fn start_from(&mut self, from: &crate::from::FromArgs) -> Result<(), CliError> {
        self.start = crate::from::load_start(from, &self.setup, &self.channels)?;
        if let Some(dir) = &from.from {
            let parts: Vec<&str> = [
                self.start.frf.as_ref().map(|_| "its FRF (no identification plays)"),
                self.start.drive.as_ref().map(|_| "its final drive (played as the first cycle)"),
            ]
            .into_iter()
            .flatten()
            .collect();
            self.warnings.push(format!("started from {}: {}", dir.display(), parts.join(" and ")));
        }
        Ok(())
    }

    /// Adds what the loader found (channel mapping, warnings) to a campaign's summary.
    pub fn annotate(&self, summary: &mut rigloop_rundir::Summary) {
        summary.target_channels = self.target_channels.clone();
        summary.warnings.extend(self.warnings.iter().cloned());
    }
}

/// Builds and checks the model, simulates the target when it is not measured, and sets up the
/// campaign; every failure is bad input (exit 2) naming the key.
pub fn prepare(loaded: Loaded) -> Result<Prepared, CliError> {
    let (scenario, target_channels, warnings) = (loaded.scenario, loaded.target_channels, loaded.warnings);
    let model = Model::from_spec(&scenario.model).map_err(|e| CliError::input(format!("model: {e}")))?;
    let (dt, n) = (scenario.dt(), scenario.samples());
    rigloop_stability::check_step(&model, dt).map_err(CliError::input)?;
    let (target, truths, sensor_noise) = match scenario.target.source {
        TargetSource::File => {
            let values = loaded.measured.ok_or_else(|| CliError::input("target.file: was not loaded"))?;
            (Target { values }, Truths::default(), None)
        }
        TargetSource::Simulated => {
            let force = road_force(&scenario, model.n_inputs(), n, dt).map_err(CliError::input)?;
            let lead_in = match scenario.cycle {
                rigloop_scenario::scenario::CycleKind::Transient => 0,
                rigloop_scenario::scenario::CycleKind::Periodic => scenario.settle_cycles,
            };
            let t = simulate_target(&model, dt, lead_in, force, scenario.seed, scenario.target.noise.as_ref())
                .map_err(|e| match e {
                    rigloop_rig::RigError::Failure(e) => {
                        CliError::runtime(format!("target: simulating the target on the FMU plant failed: {e}"))
                    }
                    e => CliError::input(format!(
                        "target.force: the simulated vehicle diverged under this road force ({e})"
                    )),
                })?;
            (Target { values: t.values }, Truths { clean: Some(t.clean), force: Some(t.force) }, t.sensor_noise)
        }
    };
    let channels = Channels {
        inputs: model.inputs.iter().map(|i| ChannelLabel { name: i.name.clone(), unit: "N".into() }).collect(),
        outputs: model.outputs.iter().map(|o| ChannelLabel { name: o.name.clone(), unit: o.unit.clone() }).collect(),
    };
    let setup = CampaignSetup::new(&scenario, channels.input_names(), channels.output_names(), target)
        .map_err(CliError::input)?;
    truths.check(&setup).map_err(CliError::input)?;
    Ok(Prepared {
        scenario,
        setup,
        truths,
        model,
        channels,
        sensor_noise,
        target_channels,
        warnings,
        start: Start::default(),
    })
}
