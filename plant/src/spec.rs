//! From a scenario's `[model]` section to a validated [`Model`]: a preset with parameter
//! overrides, or a custom model given element by element.

use crate::model::{Element, Input, Model, ModelError, Output};
use rigloop_scenario::scenario::ModelSpec;

impl Model {
    /// Builds a model from its scenario section: a preset (with parameter overrides) or a
    /// custom model.
    pub fn from_spec(spec: &ModelSpec) -> Result<Model, ModelError> {
        let model = match &spec.preset {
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
                }
            }
        };
        model.validate()?;
        Ok(model)
    }
}
