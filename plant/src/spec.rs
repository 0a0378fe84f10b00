//! From a scenario's `[model]` section to a validated [`Model`]: a preset with parameter
//! overrides, or a custom model given element by element.

use crate::elements::{Law, NonSmooth, BOUC_WEN_DEFAULTS};
use crate::model::{Element, Input, Model, ModelError, Output};
use crate::model::{MAX_CHANNELS, MAX_LABEL_BYTES};
use rigloop_fmu::{FmuError, FmuPlant, Interface, PlantConfig, Role};
use rigloop_scenario::scenario::{FmuInterface, ModelSpec, NonSmoothKind, NonSmoothSpec};
use std::sync::Arc;

impl Model {
    /// Builds a model from its scenario section: a preset (with parameter overrides) or a
    /// custom model.
    pub fn from_spec(spec: &ModelSpec) -> Result<Model, ModelError> {
        if spec.fmu.is_some() {
            return fmu_model(spec);
        }
        for (key, given) in [
            ("inputs", !spec.inputs.is_empty()),
            ("outputs", !spec.outputs.is_empty()),
            ("parameters", !spec.parameters.is_empty()),
            ("interface", spec.interface.is_some()),
        ] {
            if given {
                return Err(ModelError::new(format!("model.{key}"), "applies only to an FMU plant (model.fmu)"));
            }
        }
        let mut model = match &spec.preset {
            Some(name) => {
                let custom = spec.dofs.is_some() || spec.mass.is_some() || !spec.element.is_empty();
                if custom || !spec.input.is_empty() || !spec.output.is_empty() {
                    return Err(ModelError::new(
                        "model.preset",
                        "a preset cannot be combined with dofs, mass, element, input or output keys",
                    ));
                }
                crate::presets::build(name, &spec.params)?
            }
            None => {
                if !spec.params.is_empty() {
                    return Err(ModelError::new("model.params", "applies only to a preset model"));
                }
                let dofs = spec.dofs.clone().ok_or_else(|| {
                    ModelError::new("model", "needs either preset or dofs, mass, element, input and output")
                })?;
                let mass =
                    spec.mass.clone().ok_or_else(|| ModelError::new("model.mass", "is required for a custom model"))?;
                Model {
                    dofs,
                    mass,
                    elements: spec
                        .element
                        .iter()
                        .map(|e| Element {
                            name: e.name.clone(),
                            coupling: e.coupling.clone(),
                            k: e.k,
                            k_cubic: e.k_cubic,
                            c: e.c,
                        })
                        .collect(),
                    inputs: spec
                        .input
                        .iter()
                        .map(|i| Input { name: i.name.clone(), vector: i.vector.clone() })
                        .collect(),
                    outputs: spec
                        .output
                        .iter()
                        .map(|o| Output { name: o.name.clone(), vector: o.vector.clone(), unit: o.unit.clone() })
                        .collect(),
                    nonsmooth: Vec::new(),
                    fmu: None,
                }
            }
        };
        for (i, e) in spec.nonsmooth.iter().enumerate() {
            let element = nonsmooth(i, e, &model.dofs)?;
            model.nonsmooth.push(element);
        }
        model.validate()?;
        Ok(model)
    }
}

/// `[[model.nonsmooth]]` entry `i` as an element of a model with coordinates `dofs`: its
/// coupling from `between` or `coupling`, its law from the keys of its kind (a key of another
/// kind is refused, naming it; value ranges are checked by [`Model::validate`]).
fn nonsmooth(i: usize, e: &NonSmoothSpec, dofs: &[String]) -> Result<NonSmooth, ModelError> {
    let key = |what: &str| format!("model.nonsmooth[{i}].{what}");
    let coupling = match (&e.between, &e.coupling) {
        (Some(_), Some(_)) => {
            return Err(ModelError::new(key("coupling"), "cannot be given together with between; give one of them"))
        }
        (None, None) => {
            return Err(ModelError::new(
                key("between"),
                "is required (one or two coordinate names), or a coupling vector in its place",
            ))
        }
        (None, Some(c)) => c.clone(),
        (Some(names), None) => {
            if names.is_empty() || names.len() > 2 {
                return Err(ModelError::new(
                    key("between"),
                    format!("must name one or two coordinates, not {}", names.len()),
                ));
            }
            let mut a = vec![0.0; dofs.len()];
            for (j, name) in names.iter().enumerate() {
                let Some(at) = dofs.iter().position(|d| d == name) else {
                    return Err(ModelError::new(
                        key("between"),
                        format!(
                            "names coordinate '{name}', which the model does not have (it has: {})",
                            dofs.join(", ")
                        ),
                    ));
                };
                if a[at] != 0.0 {
                    return Err(ModelError::new(key("between"), format!("names coordinate '{name}' twice")));
                }
                a[at] = if j == 0 { 1.0 } else { -1.0 };
            }
            a
        }
    };
    // Every key the spec gives, with its name; those of the kind are taken, any other refused.
    let given: [(&str, bool); 12] = [
        ("c_compression", e.c_compression.is_some()),
        ("c_rebound", e.c_rebound.is_some()),
        ("table", e.table.is_some()),
        ("k", e.k.is_some()),
        ("c", e.c.is_some()),
        ("gap_compression", e.gap_compression.is_some()),
        ("gap_rebound", e.gap_rebound.is_some()),
        ("preload", e.preload.is_some()),
        ("alpha", e.alpha.is_some()),
        ("a", e.a.is_some()),
        ("beta", e.beta.is_some()),
        ("gamma", e.gamma.is_some()),
    ];
    let applies: &[&str] = match e.kind {
        NonSmoothKind::Damper => &["c_compression", "c_rebound", "table"],
        NonSmoothKind::BumpStop => &["k", "gap_compression", "gap_rebound"],
        NonSmoothKind::Contact => &["k", "c", "preload"],
        NonSmoothKind::BoucWen => &["k", "alpha", "a", "beta", "gamma"],
    };
    let mut extra = given.iter().filter(|(name, set)| *set && !applies.contains(name)).map(|(name, _)| *name);
    if e.n.is_some() && e.kind != NonSmoothKind::BoucWen {
        return Err(ModelError::new(key("n"), format!("does not apply to a {} element", e.kind.as_str())));
    }
    if let Some(name) = extra.next() {
        return Err(ModelError::new(key(name), format!("does not apply to a {} element", e.kind.as_str())));
    }
    let required = |what: &str, x: Option<f64>| {
        x.ok_or_else(|| ModelError::new(key(what), format!("is required for a {} element", e.kind.as_str())))
    };
    let law = match e.kind {
        NonSmoothKind::Damper => match &e.table {
            Some(points) => {
                if e.c_compression.is_some() || e.c_rebound.is_some() {
                    return Err(ModelError::new(
                        key("table"),
                        "cannot be given together with c_compression or c_rebound; give the table or the coefficients",
                    ));
                }
                Law::DamperTable {
                    velocity: points.iter().map(|p| p[0]).collect(),
                    force: points.iter().map(|p| p[1]).collect(),
                }
            }
            None => Law::Damper {
                c_compression: required("c_compression", e.c_compression)?,
                c_rebound: required("c_rebound", e.c_rebound)?,
            },
        },
        NonSmoothKind::BumpStop => {
            Law::BumpStop { k: required("k", e.k)?, gap_compression: e.gap_compression, gap_rebound: e.gap_rebound }
        }
        NonSmoothKind::Contact => {
            Law::Contact { k: required("k", e.k)?, c: e.c.unwrap_or(0.0), preload: e.preload.unwrap_or(0.0) }
        }
        NonSmoothKind::BoucWen => {
            let (alpha, a, beta, gamma, n) = BOUC_WEN_DEFAULTS;
            Law::BoucWen {
                k: required("k", e.k)?,
                alpha: e.alpha.unwrap_or(alpha),
                a: e.a.unwrap_or(a),
                beta: e.beta.unwrap_or(beta),
                gamma: e.gamma.unwrap_or(gamma),
                n: e.n.unwrap_or(n),
            }
        }
    };
    Ok(NonSmooth { name: e.name.clone(), coupling, law })
}

/// An FMU plant from its scenario section (`[model] fmu = ...`): the keys checked, the FMU
/// validated against them and loaded ([`FmuPlant::load`]), every failure one sentence naming
/// the key at fault.
fn fmu_model(spec: &ModelSpec) -> Result<Model, ModelError> {
    let path = spec.fmu.clone().expect("called for an FMU plant");
    let lumped = spec.preset.is_some()
        || spec.dofs.is_some()
        || spec.mass.is_some()
        || !spec.element.is_empty()
        || !spec.input.is_empty()
        || !spec.output.is_empty()
        || !spec.params.is_empty()
        || !spec.nonsmooth.is_empty();
    if lumped {
        return Err(ModelError::new(
            "model.fmu",
            "an FMU plant cannot be combined with preset, params, dofs, mass, element, input, output or nonsmooth keys",
        ));
    }
    for (key, names) in [("model.inputs", &spec.inputs), ("model.outputs", &spec.outputs)] {
        if names.is_empty() || names.len() > MAX_CHANNELS {
            return Err(ModelError::new(
                key,
                format!("must name between 1 and {MAX_CHANNELS} FMU variables, not {}", names.len()),
            ));
        }
        if let Some(long) = names.iter().find(|n| n.len() > MAX_LABEL_BYTES) {
            return Err(ModelError::new(key, format!("'{long}' is longer than {MAX_LABEL_BYTES} bytes")));
        }
    }
    if let Some((name, value)) = spec.parameters.iter().find(|(_, v)| !v.is_finite()) {
        return Err(ModelError::new(format!("model.parameters.{name}"), format!("must be finite, not {value}")));
    }
    let config = PlantConfig {
        path,
        inputs: spec.inputs.clone(),
        outputs: spec.outputs.clone(),
        parameters: spec.parameters.clone(),
        interface: spec.interface.map(|i| match i {
            FmuInterface::ModelExchange => Interface::ModelExchange,
            FmuInterface::CoSimulation => Interface::CoSimulation,
        }),
    };
    let plant = FmuPlant::load(config).map_err(|e| {
        let key = match &e {
            FmuError::UnknownVariable { role, name, .. }
            | FmuError::WrongVariable { role, name, .. }
            | FmuError::Duplicate { role, name } => match role {
                Role::Input => "model.inputs".to_string(),
                Role::Output => "model.outputs".to_string(),
                Role::Parameter => format!("model.parameters.{name}"),
            },
            FmuError::InterfaceNotOffered { .. } => "model.interface".to_string(),
            FmuError::Call { .. } | FmuError::Instantiate { .. } => "model.parameters".to_string(),
            _ => "model.fmu".to_string(),
        };
        ModelError::new(key, e.to_string())
    })?;
    let units = |u: &[String]| -> Vec<String> {
        u.iter()
            .map(|u| if u.is_empty() { "1".to_string() } else { u.chars().take(MAX_LABEL_BYTES).collect() })
            .collect()
    };
    let out_units = units(plant.output_units());
    Ok(Model {
        dofs: Vec::new(),
        mass: Vec::new(),
        elements: Vec::new(),
        inputs: spec.inputs.iter().map(|n| Input { name: n.clone(), vector: Vec::new() }).collect(),
        outputs: spec
            .outputs
            .iter()
            .zip(out_units)
            .map(|(n, unit)| Output { name: n.clone(), vector: Vec::new(), unit })
            .collect(),
        nonsmooth: Vec::new(),
        fmu: Some(Arc::new(plant)),
    })
}
