//! `modelDescription.xml` of an FMI 2.0 or FMI 3.0 FMU: what rigloop reads of it (the interfaces
//! and their model identifiers, the variables, the number of continuous states and event
//! indicators). The FMI version is read first, so a file of another version is refused by its
//! version, not by its structure. FMI 2.0 lists `<ScalarVariable>`s with a type child
//! (`<Real>`, ...); FMI 3.0 lists typed elements (`<Float64>`, `<Int32>`, ...) directly, counts
//! its states by `<ContinuousStateDerivative>` and names its instantiation token
//! `instantiationToken` instead of `guid`.

/// The two FMI interfaces (both versions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange: the importer integrates the FMU's derivatives (rigloop: RK4 at `dt`).
    ModelExchange,
    /// Co-Simulation: the FMU integrates itself, one `fmi2DoStep` (`fmi3DoStep`) per sample.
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
    /// rigloop ramps the input over the step as its own kernels do. Always false for FMI 3.0,
    /// which has no input derivatives: its inputs are held over a step.
    pub can_interpolate_inputs: bool,
    /// The FMU needs its authoring tool running (rigloop cannot provide it).
    pub needs_execution_tool: bool,
}

/// A variable's type: FMI 2.0's type element, or FMI 3.0's variable element.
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
    /// FMI 3.0 `<Float64>`: the only FMI 3.0 type rigloop connects.
    Float64,
    /// FMI 3.0 `<Float32>`.
    Float32,
    /// FMI 3.0 `<Int8>` ... `<UInt64>`: the element name.
    Int(&'static str),
    /// FMI 3.0 `<Binary>`.
    Binary,
    /// FMI 3.0 `<Clock>`.
    Clock,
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
            VarType::Float64 => "Float64",
            VarType::Float32 => "Float32",
            VarType::Int(name) => name,
            VarType::Binary => "Binary",
            VarType::Clock => "Clock",
        }
    }

    /// A 64-bit real scalar: FMI 2.0 `Real` or FMI 3.0 `Float64`, what rigloop's channels and
    /// parameters must be.
    pub fn is_real(self) -> bool {
        matches!(self, VarType::Real | VarType::Float64)
    }
}

/// FMI 3.0's integer element names.
const INT_TYPES: [&str; 8] = ["Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"];

/// One variable (`<ScalarVariable>` in FMI 2.0, a typed element in FMI 3.0).
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Its value reference (what `fmi2GetReal`/`fmi3GetFloat64` take).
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
    /// FMI 3.0: it is an array (it has `<Dimension>` children); rigloop connects scalars only.
    pub array: bool,
}

/// What rigloop reads of `modelDescription.xml`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// The `fmiVersion` attribute (`2.0` or `3.0`, possibly with a patch number).
    pub fmi_version: String,
    /// The model's name.
    pub model_name: String,
    /// The GUID `fmi2Instantiate` is given (FMI 2.0 `guid`), or the instantiation token the
    /// FMI 3.0 instantiate functions are given (`instantiationToken`).
    pub guid: String,
    /// The generating tool, when declared.
    pub generation_tool: Option<String>,
    /// The Model Exchange interface, when offered.
    pub model_exchange: Option<InterfaceInfo>,
    /// The Co-Simulation interface, when offered.
    pub co_simulation: Option<InterfaceInfo>,
    /// The scalar variables in file order.
    pub variables: Vec<Variable>,
    /// Number of continuous states (`ModelStructure/Derivatives` entries in FMI 2.0,
    /// `ModelStructure/ContinuousStateDerivative` elements in FMI 3.0).
    pub n_states: usize,
    /// Number of event indicators.
    pub n_event_indicators: usize,
}

/// Why a description cannot be read: an unsupported version, or a structural fault.
#[derive(Debug, Clone, PartialEq)]
pub enum DescriptionError {
    /// `fmiVersion` is neither 2.0 nor 3.0.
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
        let is = |v: &str| version == v || version.strip_prefix(v).is_some_and(|rest| rest.starts_with('.'));
        let fmi3 = if is("2.0") {
            false
        } else if is("3.0") {
            true
        } else {
            return Err(DescriptionError::Version(version.to_string()));
        };
        let required =
            |name: &str| root.attribute(name).map(str::to_string).ok_or_else(|| bad(format!("no {name} attribute")));
        let model_name = required("modelName")?;
        let guid = required(if fmi3 { "instantiationToken" } else { "guid" })?;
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
                can_interpolate_inputs: !fmi3 && flag("canInterpolateInputs"),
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
            let elements = list.children().filter(|n| n.is_element());
            for (i, v) in elements.enumerate() {
                if !fmi3 && !v.has_tag_name("ScalarVariable") {
                    continue;
                }
                let what = if fmi3 { "variable" } else { "ScalarVariable" };
                let name = v.attribute("name").ok_or_else(|| bad(format!("{what} {} has no name", i + 1)))?;
                let vr = v
                    .attribute("valueReference")
                    .ok_or_else(|| bad(format!("variable '{name}' has no valueReference")))?;
                let value_reference = vr
                    .parse()
                    .map_err(|_| bad(format!("variable '{name}': valueReference \"{vr}\" is not a number")))?;
                // FMI 2.0: the type is a child element holding unit and start; FMI 3.0: the
                // variable's own element is its type and holds them.
                let ty = if fmi3 {
                    v
                } else {
                    v.children()
                        .find(|n| n.is_element())
                        .ok_or_else(|| bad(format!("variable '{name}' has no type element")))?
                };
                let kind = match (fmi3, ty.tag_name().name()) {
                    (false, "Real") => VarType::Real,
                    (false, "Integer") => VarType::Integer,
                    (false, "Enumeration") | (true, "Enumeration") => VarType::Enumeration,
                    (_, "Boolean") => VarType::Boolean,
                    (_, "String") => VarType::String,
                    (true, "Float64") => VarType::Float64,
                    (true, "Float32") => VarType::Float32,
                    (true, "Binary") => VarType::Binary,
                    (true, "Clock") => VarType::Clock,
                    (true, other) if INT_TYPES.contains(&other) => {
                        VarType::Int(INT_TYPES.into_iter().find(|t| *t == other).expect("contained"))
                    }
                    (_, other) => return Err(bad(format!("variable '{name}' has type element <{other}>"))),
                };
                variables.push(Variable {
                    name: name.to_string(),
                    value_reference,
                    causality: v.attribute("causality").unwrap_or("local").to_string(),
                    variability: v
                        .attribute("variability")
                        .unwrap_or(if kind.is_real() || kind == VarType::Float32 || !fmi3 {
                            "continuous"
                        } else {
                            "discrete"
                        })
                        .to_string(),
                    kind,
                    unit: ty.attribute("unit").map(str::to_string),
                    start: ty.attribute("start").map(str::to_string),
                    description: v.attribute("description").map(str::to_string),
                    array: fmi3 && v.children().any(|n| n.has_tag_name("Dimension")),
                });
            }
        }
        let structure = root.children().find(|n| n.has_tag_name("ModelStructure"));
        let n_states = if fmi3 {
            structure.map(|s| s.children().filter(|n| n.has_tag_name("ContinuousStateDerivative")).count())
        } else {
            structure
                .and_then(|s| s.children().find(|n| n.has_tag_name("Derivatives")))
                .map(|d| d.children().filter(|n| n.has_tag_name("Unknown")).count())
        }
        .unwrap_or(0);
        // FMI 3.0 lists its event indicators in ModelStructure.
        let n_event_indicators = match structure {
            Some(s) if fmi3 => s.children().filter(|n| n.has_tag_name("EventIndicator")).count(),
            _ => n_event_indicators,
        };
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

    /// Whether this is an FMI 3.0 description.
    pub fn is_fmi3(&self) -> bool {
        self.fmi_version.starts_with('3')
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

    const MINIMAL3: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{t}">
  <ModelExchange modelIdentifier="m_me"/>
  <CoSimulation modelIdentifier="m_cs" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent"/>
    <Float64 name="u" valueReference="3" causality="input" unit="N" start="1.5" description="force"/>
    <Float64 name="x" valueReference="4"/>
    <Float64 name="der(x)" valueReference="5" derivative="4"/>
    <Int32 name="n" valueReference="6" causality="parameter" variability="fixed" start="2"/>
    <Float64 name="a" valueReference="7" causality="input" start="0 0"><Dimension start="2"/></Float64>
  </ModelVariables>
  <ModelStructure>
    <ContinuousStateDerivative valueReference="5"/>
    <InitialUnknown valueReference="5"/>
    <EventIndicator valueReference="4"/>
  </ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn an_fmi3_description_is_read_from_its_typed_elements() {
        let d = ModelDescription::parse(MINIMAL3).unwrap();
        assert!(d.is_fmi3());
        assert_eq!((d.model_name.as_str(), d.guid.as_str()), ("m", "{t}"));
        assert_eq!(d.interfaces(), vec![Interface::ModelExchange, Interface::CoSimulation]);
        assert_eq!(d.model_exchange.as_ref().unwrap().model_identifier, "m_me");
        assert!(!d.co_simulation.as_ref().unwrap().can_interpolate_inputs);
        assert_eq!((d.n_states, d.n_event_indicators), (1, 1));
        let u = d.variable("u").unwrap();
        assert_eq!(
            (u.value_reference, u.kind, u.unit.as_deref(), u.start.as_deref(), u.description.as_deref()),
            (3, VarType::Float64, Some("N"), Some("1.5"), Some("force"))
        );
        assert!(u.kind.is_real() && !u.array);
        let x = d.variable("x").unwrap();
        assert_eq!((x.causality.as_str(), x.variability.as_str()), ("local", "continuous"));
        let n = d.variable("n").unwrap();
        assert_eq!((n.kind, n.kind.as_str(), n.kind.is_real()), (VarType::Int("Int32"), "Int32", false));
        assert!(d.variable("a").unwrap().array);
        // FMI 3.0 names its token instantiationToken; a 2.0 guid does not stand in for it.
        let no_token = MINIMAL3.replace("instantiationToken", "guid");
        assert_eq!(
            ModelDescription::parse(&no_token),
            Err(DescriptionError::Invalid("no instantiationToken attribute".into()))
        );
        // FMI 2.0 type names are not FMI 3.0 elements.
        let real =
            MINIMAL3.replace("<Float64 name=\"x\" valueReference=\"4\"/>", "<Real name=\"x\" valueReference=\"4\"/>");
        assert!(matches!(ModelDescription::parse(&real), Err(DescriptionError::Invalid(m)) if m.contains("<Real>")));
    }

    #[test]
    fn other_versions_and_broken_descriptions_are_refused() {
        for v in ["1.0", "4.0", "3.0-beta", "2.00"] {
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
