//! `modelDescription.xml` of an FMI 2.0 FMU: what rigloop reads of it (the interfaces and their
//! model identifiers, the scalar variables, the number of continuous states and event
//! indicators). The FMI version is read first, so a file of another version is refused by its
//! version, not by its structure.

/// The two FMI 2.0 interfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange: the importer integrates the FMU's derivatives (rigloop: RK4 at `dt`).
    ModelExchange,
    /// Co-Simulation: the FMU integrates itself, one `fmi2DoStep` per sample.
    CoSimulation,
}

impl Interface {
    /// The scenario spelling (`model-exchange`, `co-simulation`).
    pub fn as_str(self) -> &'static str {
        match self {
            Interface::ModelExchange => "model-exchange",
            Interface::CoSimulation => "co-simulation",
        }
    }
}

/// What one interface element (`<ModelExchange>` or `<CoSimulation>`) says.
#[derive(Debug, Clone, PartialEq)]
pub struct InterfaceInfo {
    /// The shared library's base name (`binaries/<platform>/<modelIdentifier>.so`).
    pub model_identifier: String,
    /// Co-Simulation: the FMU takes input derivatives (`fmi2SetRealInputDerivatives`), so
    /// rigloop ramps the input over the step as its own kernels do.
    pub can_interpolate_inputs: bool,
    /// The FMU needs its authoring tool running (rigloop cannot provide it).
    pub needs_execution_tool: bool,
}

/// A scalar variable's type element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// `<Real>`.
    Real,
    /// `<Integer>`.
    Integer,
    /// `<Boolean>`.
    Boolean,
    /// `<String>`.
    String,
    /// `<Enumeration>`.
    Enumeration,
}

impl VarType {
    /// The element name.
    pub fn as_str(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        }
    }
}

/// One `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Its value reference (what `fmi2GetReal`/`fmi2SetReal` take).
    pub value_reference: u32,
    /// `parameter`, `calculatedParameter`, `input`, `output`, `local` or `independent`
    /// (FMI's default `local` when absent).
    pub causality: String,
    /// `constant`, `fixed`, `tunable`, `discrete` or `continuous` (default `continuous`).
    pub variability: String,
    /// Its type.
    pub kind: VarType,
    /// Its unit (Real only), when declared.
    pub unit: Option<String>,
    /// Its start value as written, when declared.
    pub start: Option<String>,
    /// Its description, when declared.
    pub description: Option<String>,
}

/// What rigloop reads of `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// The `fmiVersion` attribute (`2.0`).
    pub fmi_version: String,
    /// The model's name.
    pub model_name: String,
    /// The GUID `fmi2Instantiate` is given.
    pub guid: String,
    /// The generating tool, when declared.
    pub generation_tool: Option<String>,
    /// The Model Exchange interface, when offered.
    pub model_exchange: Option<InterfaceInfo>,
    /// The Co-Simulation interface, when offered.
    pub co_simulation: Option<InterfaceInfo>,
    /// The scalar variables in file order.
    pub variables: Vec<Variable>,
    /// Number of continuous states (`ModelStructure/Derivatives` entries).
    pub n_states: usize,
    /// Number of event indicators.
    pub n_event_indicators: usize,
}

/// Why a description cannot be read: an unsupported version, or a structural fault.
#[derive(Debug, Clone, PartialEq)]
pub enum DescriptionError {
    /// `fmiVersion` is not 2.0.
    Version(String),
    /// Anything else, in words.
    Invalid(String),
}

impl ModelDescription {
    /// Parses the text of `modelDescription.xml`.
    pub fn parse(text: &str) -> Result<ModelDescription, DescriptionError> {
        let bad = |s: String| DescriptionError::Invalid(s);
        let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("not XML: {e}")))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(bad(format!("the root element is <{}>, not <fmiModelDescription>", root.tag_name().name())));
        }
        let version = root.attribute("fmiVersion").ok_or_else(|| bad("no fmiVersion attribute".into()))?;
        if version != "2.0" && !version.starts_with("2.0.") {
            return Err(DescriptionError::Version(version.to_string()));
        }
        let required =
            |name: &str| root.attribute(name).map(str::to_string).ok_or_else(|| bad(format!("no {name} attribute")));
        let model_name = required("modelName")?;
        let guid = required("guid")?;
        let n_event_indicators = match root.attribute("numberOfEventIndicators") {
            Some(s) => s.parse().map_err(|_| bad(format!("numberOfEventIndicators = \"{s}\" is not a count")))?,
            None => 0,
        };
        let interface = |tag: &str| -> Result<Option<InterfaceInfo>, DescriptionError> {
            let Some(node) = root.children().find(|n| n.has_tag_name(tag)) else { return Ok(None) };
            let model_identifier = node
                .attribute("modelIdentifier")
                .filter(|s| !s.is_empty())
                .ok_or_else(|| bad(format!("<{tag}> has no modelIdentifier")))?;
            if model_identifier.contains(['/', '\\']) || model_identifier.starts_with('.') {
                return Err(bad(format!("<{tag}> modelIdentifier \"{model_identifier}\" is not a plain name")));
            }
            let flag = |name: &str| node.attribute(name) == Some("true");
            Ok(Some(InterfaceInfo {
                model_identifier: model_identifier.to_string(),
                can_interpolate_inputs: flag("canInterpolateInputs"),
                needs_execution_tool: flag("needsExecutionTool"),
            }))
        };
        let model_exchange = interface("ModelExchange")?;
        let co_simulation = interface("CoSimulation")?;
        if model_exchange.is_none() && co_simulation.is_none() {
            return Err(bad("it declares neither <ModelExchange> nor <CoSimulation>".into()));
        }
        let mut variables = Vec::new();
        if let Some(list) = root.children().find(|n| n.has_tag_name("ModelVariables")) {
            for (i, v) in list.children().filter(|n| n.has_tag_name("ScalarVariable")).enumerate() {
                let name = v.attribute("name").ok_or_else(|| bad(format!("ScalarVariable {} has no name", i + 1)))?;
                let vr = v
                    .attribute("valueReference")
                    .ok_or_else(|| bad(format!("variable '{name}' has no valueReference")))?;
                let value_reference = vr
                    .parse()
                    .map_err(|_| bad(format!("variable '{name}': valueReference \"{vr}\" is not a number")))?;
                let ty = v
                    .children()
                    .find(|n| n.is_element())
                    .ok_or_else(|| bad(format!("variable '{name}' has no type element")))?;
                let kind = match ty.tag_name().name() {
                    "Real" => VarType::Real,
                    "Integer" => VarType::Integer,
                    "Boolean" => VarType::Boolean,
                    "String" => VarType::String,
                    "Enumeration" => VarType::Enumeration,
                    other => return Err(bad(format!("variable '{name}' has type element <{other}>"))),
                };
                variables.push(Variable {
                    name: name.to_string(),
                    value_reference,
                    causality: v.attribute("causality").unwrap_or("local").to_string(),
                    variability: v.attribute("variability").unwrap_or("continuous").to_string(),
                    kind,
                    unit: ty.attribute("unit").map(str::to_string),
                    start: ty.attribute("start").map(str::to_string),
                    description: v.attribute("description").map(str::to_string),
                });
            }
        }
        let n_states = root
            .children()
            .find(|n| n.has_tag_name("ModelStructure"))
            .and_then(|s| s.children().find(|n| n.has_tag_name("Derivatives")))
            .map(|d| d.children().filter(|n| n.has_tag_name("Unknown")).count())
            .unwrap_or(0);
        Ok(ModelDescription {
            fmi_version: version.to_string(),
            model_name,
            guid,
            generation_tool: root.attribute("generationTool").map(str::to_string),
            model_exchange,
            co_simulation,
            variables,
            n_states,
            n_event_indicators,
        })
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The interfaces offered, Model Exchange first.
    pub fn interfaces(&self) -> Vec<Interface> {
        let mut out = Vec::new();
        if self.model_exchange.is_some() {
            out.push(Interface::ModelExchange);
        }
        if self.co_simulation.is_some() {
            out.push(Interface::CoSimulation);
        }
        out
    }

    /// The element of `interface`, when offered.
    pub fn interface(&self, interface: Interface) -> Option<&InterfaceInfo> {
        match interface {
            Interface::ModelExchange => self.model_exchange.as_ref(),
            Interface::CoSimulation => self.co_simulation.as_ref(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}" numberOfEventIndicators="2">
  <CoSimulation modelIdentifier="m_cs" canInterpolateInputs="true"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="3" causality="input"><Real unit="N" start="1.5"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="4"><Real/></ScalarVariable>
    <ScalarVariable name="n" valueReference="5" causality="parameter" variability="fixed"><Integer start="2"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Derivatives><Unknown index="2"/></Derivatives></ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn a_description_is_read_with_fmis_defaults() {
        let d = ModelDescription::parse(MINIMAL).unwrap();
        assert_eq!((d.model_name.as_str(), d.guid.as_str()), ("m", "{g}"));
        assert_eq!(d.interfaces(), vec![Interface::CoSimulation]);
        assert!(d.co_simulation.as_ref().unwrap().can_interpolate_inputs);
        assert_eq!((d.n_states, d.n_event_indicators), (1, 2));
        let u = d.variable("u").unwrap();
        assert_eq!(
            (u.value_reference, u.kind, u.unit.as_deref(), u.start.as_deref()),
            (3, VarType::Real, Some("N"), Some("1.5"))
        );
        let x = d.variable("x").unwrap();
        assert_eq!((x.causality.as_str(), x.variability.as_str()), ("local", "continuous"));
        assert_eq!(d.variable("n").unwrap().kind, VarType::Integer);
    }

    #[test]
    fn other_versions_and_broken_descriptions_are_refused() {
        for v in ["3.0", "1.0", "3.0-beta"] {
            let text = MINIMAL.replace("fmiVersion=\"2.0\"", &format!("fmiVersion=\"{v}\""));
            assert_eq!(ModelDescription::parse(&text), Err(DescriptionError::Version(v.into())));
        }
        assert!(ModelDescription::parse(&MINIMAL.replace("2.0\"", "2.0.4\"")).is_ok());
        for (broken, words) in [
            (MINIMAL.replace(" guid=\"{g}\"", ""), "no guid"),
            (MINIMAL.replace("modelIdentifier=\"m_cs\"", "modelIdentifier=\"../evil\""), "not a plain name"),
            (MINIMAL.replace("<CoSimulation modelIdentifier=\"m_cs\" canInterpolateInputs=\"true\"/>", ""), "neither"),
            (MINIMAL.replace("valueReference=\"3\"", "valueReference=\"three\""), "not a number"),
            ("<fmu/>".to_string(), "not <fmiModelDescription>"),
            ("not xml <".to_string(), "not XML"),
        ] {
            match ModelDescription::parse(&broken) {
                Err(DescriptionError::Invalid(m)) => assert!(m.contains(words), "{m}"),
                other => panic!("{words}: {other:?}"),
            }
        }
    }
}
