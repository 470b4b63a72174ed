//! The variable table: the one list of FMU variables that the instance, the C layer and the
//! generated modelDescription.xml files all read.

use std::fmt::Write;

/// Value type of a variable (FMI 2 `Real`/`Integer`/`Boolean`, FMI 3 `Float64`/`Int32`/`Boolean`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 64-bit float.
    Real,
    /// 32-bit signed integer.
    Integer,
    /// Boolean.
    Boolean,
}

/// Role of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// The simulation time (read only).
    Independent,
    /// Fixed before initialisation (structural in FMI 3: it changes the mesh).
    Parameter,
    /// Set by the importer before each step.
    Input,
    /// Computed by the FMU.
    Output,
}

/// One variable.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Name in modelDescription.xml.
    pub name: &'static str,
    /// Value reference.
    pub vr: u32,
    /// Value type.
    pub kind: Kind,
    /// Role.
    pub causality: Causality,
    /// Unit name (declared in `UnitDefinitions`), if any.
    pub unit: Option<&'static str>,
    /// Start value (parameters and inputs), as f64 (integers and booleans exactly).
    pub start: f64,
    /// Inclusive range (parameters), if restricted.
    pub range: Option<(f64, f64)>,
    /// Description.
    pub description: &'static str,
}

/// Value reference of `time`.
pub const VR_TIME: u32 = 100;
/// Value reference of `Q_in` [m³/s].
pub const VR_Q_IN: u32 = 0;
/// Value reference of `P_out` [Pa].
pub const VR_P_OUT: u32 = 1;
/// Value reference of `P_in` [Pa].
pub const VR_P_IN: u32 = 2;
/// Value reference of `dP` [Pa].
pub const VR_DP: u32 = 3;
/// Value reference of `P_distal` [Pa].
pub const VR_P_DISTAL: u32 = 4;
/// Value reference of `WSS_max` [Pa].
pub const VR_WSS_MAX: u32 = 5;
/// Value reference of `FFR_running` [-].
pub const VR_FFR: u32 = 6;
/// Value reference of `severity` [-].
pub const VR_SEVERITY: u32 = 10;
/// Value reference of `severity_kind` (0 area, 1 diameter).
pub const VR_SEVERITY_KIND: u32 = 11;
/// Value reference of `rheology` (0 newtonian, 1 power-law, 2 carreau-yasuda, 3 casson).
pub const VR_RHEOLOGY: u32 = 12;
/// Value reference of `irregular`.
pub const VR_IRREGULAR: u32 = 13;
/// Value reference of `radius` [m].
pub const VR_RADIUS: u32 = 14;
/// Value reference of `lesion_length` [m].
pub const VR_LESION_LENGTH: u32 = 15;
/// Value reference of `mesh_level`.
pub const VR_MESH_LEVEL: u32 = 16;
/// Value reference of `max_step` [s].
pub const VR_MAX_STEP: u32 = 17;

// one row of the table: positional arguments read as the table's columns
#[allow(clippy::too_many_arguments)]
const fn var(
    name: &'static str,
    vr: u32,
    kind: Kind,
    causality: Causality,
    unit: Option<&'static str>,
    start: f64,
    range: Option<(f64, f64)>,
    description: &'static str,
) -> Var {
    Var {
        name,
        vr,
        kind,
        causality,
        unit,
        start,
        range,
        description,
    }
}

use Causality::{Independent, Input, Output, Parameter};
use Kind::{Boolean, Integer, Real};

/// All variables, in modelDescription order.
pub const VARS: &[Var] = &[
    var(
        "time",
        VR_TIME,
        Real,
        Independent,
        Some("s"),
        0.0,
        None,
        "Simulation time",
    ),
    var(
        "Q_in",
        VR_Q_IN,
        Real,
        Input,
        Some("m3/s"),
        1e-6,
        None,
        "Flow into the lesion",
    ),
    var(
        "P_out",
        VR_P_OUT,
        Real,
        Input,
        Some("Pa"),
        10000.0,
        None,
        "Outlet (distal) pressure",
    ),
    var(
        "P_in",
        VR_P_IN,
        Real,
        Output,
        Some("Pa"),
        0.0,
        None,
        "Area-averaged inlet pressure",
    ),
    var(
        "dP",
        VR_DP,
        Real,
        Output,
        Some("Pa"),
        0.0,
        None,
        "Pressure drop P_in - P_out",
    ),
    var(
        "P_distal",
        VR_P_DISTAL,
        Real,
        Output,
        Some("Pa"),
        0.0,
        None,
        "Area-averaged pressure at the distal probe",
    ),
    var(
        "WSS_max",
        VR_WSS_MAX,
        Real,
        Output,
        Some("Pa"),
        0.0,
        None,
        "Largest wall shear stress",
    ),
    var(
        "FFR_running",
        VR_FFR,
        Real,
        Output,
        None,
        0.0,
        None,
        "Time mean of P_distal over time mean of P_in since the start",
    ),
    var(
        "severity",
        VR_SEVERITY,
        Real,
        Parameter,
        None,
        0.5,
        Some((0.01, 0.95)),
        "Lesion severity (fraction, see severity_kind)",
    ),
    var(
        "severity_kind",
        VR_SEVERITY_KIND,
        Integer,
        Parameter,
        None,
        0.0,
        Some((0.0, 1.0)),
        "0: area fraction, 1: diameter fraction",
    ),
    var(
        "rheology",
        VR_RHEOLOGY,
        Integer,
        Parameter,
        None,
        0.0,
        Some((0.0, 3.0)),
        "0 newtonian, 1 power-law, 2 carreau-yasuda, 3 casson",
    ),
    var(
        "irregular",
        VR_IRREGULAR,
        Boolean,
        Parameter,
        None,
        0.0,
        None,
        "Irregular (rippled) lesion instead of the smooth cosine one",
    ),
    var(
        "radius",
        VR_RADIUS,
        Real,
        Parameter,
        Some("m"),
        1.5e-3,
        Some((2e-4, 1e-2)),
        "Vessel radius R0",
    ),
    var(
        "lesion_length",
        VR_LESION_LENGTH,
        Real,
        Parameter,
        Some("m"),
        6e-3,
        Some((1e-4, 0.1)),
        "Lesion length Ls",
    ),
    var(
        "mesh_level",
        VR_MESH_LEVEL,
        Integer,
        Parameter,
        None,
        -1.0,
        Some((-1.0, 6.0)),
        "Mesh: -1 the graded grid-converged default; 0-6 the uniform levels (0 coarse and fast)",
    ),
    var(
        "max_step",
        VR_MAX_STEP,
        Real,
        Parameter,
        Some("s"),
        5e-3,
        Some((1e-6, 1.0)),
        "Largest internal time step; longer communication steps are split evenly",
    ),
];

/// The variable of a value reference.
pub fn lookup(vr: u32) -> Option<(usize, &'static Var)> {
    VARS.iter().enumerate().find(|(_, v)| v.vr == vr)
}

/// Model name of both FMUs; also the `modelIdentifier` (the shared library is `Stenosis2D.so`).
pub const MODEL_NAME: &str = "Stenosis2D";

/// The GUID (FMI 2) and instantiation token (FMI 3): an FNV-1a hash of the variable table and
/// the crate version, so an FMU whose table differs from the library's is refused.
pub fn token() -> String {
    let mut text = String::from(env!("CARGO_PKG_VERSION"));
    for v in VARS {
        let _ = write!(
            text,
            "|{}:{}:{:?}:{:?}:{:?}:{}",
            v.name, v.vr, v.kind, v.causality, v.unit, v.start
        );
    }
    let fnv = |seed: u64| {
        text.bytes().fold(seed, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x84222325_cbf29ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_start(v: &Var) -> String {
    match v.kind {
        Kind::Real => format!("{:e}", v.start),
        Kind::Integer => format!("{}", v.start as i64),
        Kind::Boolean => (if v.start != 0.0 { "true" } else { "false" }).into(),
    }
}

const UNITS: &str = r#"  <UnitDefinitions>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="m3/s"><BaseUnit m="3" s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
"#;

fn header(version: &str, token_attr: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"{version}\" \
         modelName=\"{MODEL_NAME}\" {token_attr}=\"{}\" description=\"2D axisymmetric stenosis \
         model: pressure drop, distal pressure and wall shear from inlet flow\" \
         generationTool=\"hemocosim {}\" variableNamingConvention=\"flat\">\n",
        token(),
        env!("CARGO_PKG_VERSION")
    )
}

fn default_experiment() -> String {
    let step = VARS
        .iter()
        .find(|v| v.vr == VR_MAX_STEP)
        .map_or(5e-3, |v| v.start);
    format!("  <DefaultExperiment startTime=\"0\" stopTime=\"0.1\" stepSize=\"{step:e}\"/>\n")
}

/// modelDescription.xml of the FMI 2.0 co-simulation FMU.
pub fn model_description_fmi2() -> String {
    let mut s = header("2.0", "guid");
    s.push_str(
        "  <CoSimulation modelIdentifier=\"Stenosis2D\" canHandleVariableCommunicationStepSize=\
         \"true\" canInterpolateInputs=\"false\" canGetAndSetFMUstate=\"true\" \
         canSerializeFMUstate=\"true\" canNotUseMemoryManagementFunctions=\"true\"/>\n",
    );
    s.push_str(UNITS);
    s.push_str(&default_experiment());
    s.push_str("  <ModelVariables>\n");
    for (i, v) in VARS.iter().enumerate() {
        let (caus, var, init) = match v.causality {
            Independent => ("independent", "continuous", ""),
            Parameter => ("parameter", "fixed", " initial=\"exact\""),
            Input => ("input", "continuous", ""),
            Output => ("output", "continuous", " initial=\"calculated\""),
        };
        let _ = writeln!(
            s,
            "    <!-- index {} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" \
             description=\"{}\" causality=\"{caus}\" variability=\"{var}\"{init}>",
            i + 1,
            v.name,
            v.vr,
            xml_escape(v.description)
        );
        let tag = match v.kind {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
        };
        let mut attrs = String::new();
        if let Some(u) = v.unit {
            let _ = write!(attrs, " unit=\"{u}\"");
        }
        if let (Some((lo, hi)), false) = (v.range, v.kind == Kind::Boolean) {
            match v.kind {
                Kind::Integer => {
                    let _ = write!(attrs, " min=\"{}\" max=\"{}\"", lo as i64, hi as i64);
                }
                _ => {
                    let _ = write!(attrs, " min=\"{lo:e}\" max=\"{hi:e}\"");
                }
            }
        }
        if matches!(v.causality, Parameter | Input) {
            let _ = write!(attrs, " start=\"{}\"", fmt_start(v));
        }
        let _ = writeln!(s, "      <{tag}{attrs}/>\n    </ScalarVariable>");
    }
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<usize> = VARS
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Output)
        .map(|(i, _)| i + 1)
        .collect();
    for i in &outputs {
        let _ = writeln!(s, "      <Unknown index=\"{i}\"/>");
    }
    s.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for i in &outputs {
        let _ = writeln!(s, "      <Unknown index=\"{i}\"/>");
    }
    s.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// modelDescription.xml of the FMI 3.0 co-simulation FMU (parameters are structural: they
/// define the mesh).
pub fn model_description_fmi3() -> String {
    let mut s = header("3.0", "instantiationToken");
    s.push_str(
        "  <CoSimulation modelIdentifier=\"Stenosis2D\" canHandleVariableCommunicationStepSize=\
         \"true\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\" \
         providesIntermediateUpdate=\"false\" hasEventMode=\"false\"/>\n",
    );
    s.push_str(UNITS);
    s.push_str(&default_experiment());
    s.push_str("  <ModelVariables>\n");
    for v in VARS {
        let (caus, var) = match v.causality {
            Independent => ("independent", "continuous"),
            Parameter => ("structuralParameter", "fixed"),
            Input => ("input", "continuous"),
            Output => ("output", "continuous"),
        };
        let tag = match v.kind {
            Kind::Real => "Float64",
            Kind::Integer => "Int32",
            Kind::Boolean => "Boolean",
        };
        let mut attrs = String::new();
        if let Some(u) = v.unit {
            let _ = write!(attrs, " unit=\"{u}\"");
        }
        if let (Some((lo, hi)), false) = (v.range, v.kind == Kind::Boolean) {
            match v.kind {
                Kind::Integer => {
                    let _ = write!(attrs, " min=\"{}\" max=\"{}\"", lo as i64, hi as i64);
                }
                _ => {
                    let _ = write!(attrs, " min=\"{lo:e}\" max=\"{hi:e}\"");
                }
            }
        }
        match v.causality {
            Parameter => {
                let _ = write!(attrs, " initial=\"exact\" start=\"{}\"", fmt_start(v));
            }
            Input => {
                let _ = write!(attrs, " start=\"{}\"", fmt_start(v));
            }
            Output => attrs.push_str(" initial=\"calculated\""),
            Independent => {}
        }
        let _ = writeln!(
            s,
            "    <{tag} name=\"{}\" valueReference=\"{}\" description=\"{}\" \
             causality=\"{caus}\" variability=\"{var}\"{attrs}/>",
            v.name,
            v.vr,
            xml_escape(v.description)
        );
    }
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for v in VARS.iter().filter(|v| v.causality == Output) {
        let _ = writeln!(s, "    <Output valueReference=\"{}\"/>", v.vr);
    }
    for v in VARS.iter().filter(|v| v.causality == Output) {
        let _ = writeln!(s, "    <InitialUnknown valueReference=\"{}\"/>", v.vr);
    }
    s.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    s
}
