//! The experiment description: one parameter set shared by the node and the
//! CLI, read from a ROS 2 params file (`node: {ros__parameters: {...}}`).
//!
//! Everything is SI (m, Pa, N/m, J/m^2). Validation happens here, once, so the
//! model only ever sees a physically meaningful scene.

use std::fmt;
use std::path::Path;

use serde::Serialize;

use crate::events::EventParams;
use crate::model::{Cell, Contact, ModelScene};

/// Suction pressure of the paper's example: 2.5 cmH2O in Pa.
pub const EXAMPLE_PRESSURE: f64 = 2.5 * CMH2O;
/// One centimetre of water in Pa (conventional, g = 9.80665 m/s^2).
pub const CMH2O: f64 = 98.0665;

/// Which model tier turns a deflection into a force (DESIGN.md, "Model tiers").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Tier {
    Linear,
    Table,
    Exact,
    Auto,
}

impl Tier {
    pub fn as_str(self) -> &'static str {
        match self {
            Tier::Linear => "linear",
            Tier::Table => "table",
            Tier::Exact => "exact",
            Tier::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Tier {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, ParamError> {
        match s {
            "linear" => Ok(Tier::Linear),
            "table" => Ok(Tier::Table),
            "exact" => Ok(Tier::Exact),
            "auto" => Ok(Tier::Auto),
            _ => Err(ParamError::invalid(
                "tier",
                s,
                "must be one of linear, table, exact, auto",
            )),
        }
    }
}

impl fmt::Display for Tier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The QoS of the node's input subscriptions (`input_qos`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputQos {
    /// Reliable, volatile, keep last 1000: hears reliable publishers only.
    Reliable,
    /// rclcpp's SensorDataQoS: best effort, volatile, keep last 5; hears
    /// best-effort and reliable publishers (REP 2003: sensor drivers
    /// publish best effort).
    SensorData,
}

impl InputQos {
    pub fn as_str(self) -> &'static str {
        match self {
            InputQos::Reliable => "reliable",
            InputQos::SensorData => "sensor_data",
        }
    }
}

impl std::str::FromStr for InputQos {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, ParamError> {
        match s {
            "reliable" => Ok(InputQos::Reliable),
            "sensor_data" => Ok(InputQos::SensorData),
            _ => Err(ParamError::invalid(
                "input_qos",
                s,
                "must be reliable or sensor_data",
            )),
        }
    }
}

/// A parameter value as ROS 2 types it.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x:e}"),
            ParamValue::String(s) => write!(f, "{s:?}"),
        }
    }
}

/// The kind of a parameter, for declaring it as a ROS parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    Double,
    String,
}

/// One entry of the parameter table: its name, type and what it means.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub kind: ParamKind,
    pub description: &'static str,
}

/// Every parameter, in the order of DESIGN.md's params file.
pub const PARAMS: &[ParamSpec] = &[
    spec_s("contact", "fixed | free: glued contact (BFP bead, flat rod) or a flat surface with free contact radius"),
    spec_d("pipette_radius", "Rp, inner pipette radius (m)"),
    spec_d("cell_radius", "R0, radius of the free spherical cell part in the reference state (m)"),
    spec_d("contact_radius", "Rc, contact radius in the reference state, constant when contact is fixed (m)"),
    spec_d("projection_length", "Lp0, projection length inside the pipette in the reference state (m)"),
    spec_d("reference_pressure", "suction pressure of the reference state (Pa); 0 = same as pressure"),
    spec_d("pressure", "suction pressure used until the first pressure message (Pa)"),
    spec_d("area_modulus", "K_A, area expansivity modulus (N/m); 0 = constant area"),
    spec_d("adhesion_energy", "gamma, adhesion energy per area (J/m^2); 0 = none; free contact only"),
    spec_d("series_stiffness", "k of a transducer in series with the cell (N/m); 0 = none"),
    spec_s("tier", "linear | table | exact | auto"),
    spec_d("error_budget", "relative force error allowed for the auto tier"),
    spec_s("piezo_joint", "JointState entry carrying the piezo position; empty = the first"),
    spec_s("deflection_joint", "JointState entry (of piezo/position) carrying a cantilever's deflection, for bfp fit-stiffness; the node ignores it"),
    spec_d("piezo_zero", "piezo position at zero deflection (m)"),
    spec_d("piezo_sign", "+1 or -1: the piezo direction that lengthens the cell"),
    spec_d("pressure_offset", "subtracted from FluidPressure.fluid_pressure to give the suction (Pa)"),
    spec_d("pressure_tolerance", "relative pressure change that republishes the stiffness (the model follows every pressure)"),
    spec_d("pressure_time_constant", "time constant (s) of a first-order low-pass on the measured suction; 0 = off"),
    spec_s("input_qos", "reliable | sensor_data: QoS of the piezo and pressure subscriptions (reliable keep last 1000, or best effort keep last 5 as rclcpp's SensorDataQoS); read at start"),
    spec_s("record", "MCAP file the node records to; empty = no recording"),
    spec_s("hardware_id", "the instrument named in every /diagnostics status (hardware_id); empty = the node's fully qualified name"),
    // The contact-event detector (src/events.rs); thresholds in units of the baseline noise.
    spec_d("event_contact_threshold", "contact events: a compressive excursion starts this many noise (standard deviations of the baseline) below the baseline"),
    spec_d("event_bond_threshold", "contact events: a tensile excursion (a bond) starts this many noise above the baseline"),
    spec_d("event_clamp_threshold", "contact events: least improvement (in noise) of a ramp + plateau fit over one line for a force clamp"),
    spec_d("event_baseline_duration", "contact events: seconds of samples that give the first baseline level and noise"),
    spec_d("event_min_contact", "contact events: shortest compressive excursion that is a contact (s)"),
    spec_d("event_min_bond", "contact events: shortest tensile excursion that is a bond (s)"),
    spec_d("event_separation", "contact events: time at the baseline that ends a cycle (s)"),
    spec_d("event_rupture_time", "contact events: longest fall from half the bond's load to the baseline that is a rupture (s)"),
    spec_d("event_clamp_min_duration", "contact events: shortest plateau before a rupture that is a force clamp (s)"),
    // Calibration uncertainty (src/uncertainty.rs): 1-sigma errors of the measured inputs, 0 = not given.
    spec_d("pipette_radius_sigma", "1-sigma uncertainty of pipette_radius (m); 0 = not given"),
    spec_d("cell_radius_sigma", "1-sigma uncertainty of cell_radius (m); 0 = not given"),
    spec_d("contact_radius_sigma", "1-sigma uncertainty of contact_radius (m); 0 = not given; needs contact_radius > 0"),
    spec_d("projection_length_sigma", "1-sigma uncertainty of projection_length (m); 0 = not given"),
    spec_d("pressure_sigma", "1-sigma offset common to every suction reading and to reference_pressure (Pa); 0 = not given"),
    spec_d("area_modulus_sigma", "1-sigma uncertainty of area_modulus (N/m); 0 = not given; needs area_modulus > 0"),
    spec_d("adhesion_energy_sigma", "1-sigma uncertainty of adhesion_energy (N/m); 0 = not given; needs adhesion_energy > 0"),
    spec_d("series_stiffness_sigma", "1-sigma uncertainty of series_stiffness (N/m); 0 = not given; needs series_stiffness > 0"),
    spec_d("piezo_zero_sigma", "1-sigma uncertainty of piezo_zero, the zero of the displacement (m); 0 = not given"),
    spec_d("length_scale_sigma", "relative 1-sigma error of the video's length calibration, common to pipette, cell and contact radius and projection length; 0 = not given"),
];

const fn spec_d(name: &'static str, description: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: ParamKind::Double,
        description,
    }
}
const fn spec_s(name: &'static str, description: &'static str) -> ParamSpec {
    ParamSpec {
        name,
        kind: ParamKind::String,
        description,
    }
}

/// A parameter that could not be read or that breaks a physical limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter {name} = {value}: {reason}")]
    Invalid {
        name: String,
        value: String,
        reason: String,
    },
    #[error("unknown parameter {0:?}")]
    Unknown(String),
    #[error("params file: {0}")]
    File(String),
}

impl ParamError {
    fn invalid(name: &str, value: impl fmt::Display, reason: impl Into<String>) -> Self {
        ParamError::Invalid {
            name: name.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// The full parameter set of DESIGN.md, SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Params {
    pub contact: Contact,
    pub pipette_radius: f64,
    pub cell_radius: f64,
    pub contact_radius: f64,
    pub projection_length: f64,
    /// 0 in a file means "same as `pressure`"; resolved by [`Params::reference_pressure`].
    pub reference_pressure: f64,
    pub pressure: f64,
    pub area_modulus: f64,
    pub adhesion_energy: f64,
    pub series_stiffness: f64,
    pub tier: Tier,
    pub error_budget: f64,
    pub piezo_joint: String,
    /// The JointState entry with the cantilever deflection (`bfp fit-stiffness`).
    pub deflection_joint: String,
    pub piezo_zero: f64,
    pub piezo_sign: f64,
    pub pressure_offset: f64,
    pub pressure_tolerance: f64,
    /// s; 0 = the measured suction as it comes.
    pub pressure_time_constant: f64,
    pub input_qos: InputQos,
    pub record: String,
    /// `/diagnostics`' hardware_id; empty = the node's fully qualified name.
    pub hardware_id: String,
    /// The contact-event detector's parameters (`event_*`).
    pub events: EventParams,
    /// The measured inputs' uncertainties (`*_sigma`).
    pub sigmas: Sigmas,
}

impl Default for Params {
    /// The paper's example cell: R0 3 um, Rp 1.25 um, Rc 0.75 um, Lp0 4 um,
    /// fixed contact, dp = 2.5 cmH2O.
    fn default() -> Self {
        Params {
            contact: Contact::Fixed,
            pipette_radius: 1.25e-6,
            cell_radius: 3.0e-6,
            contact_radius: 0.75e-6,
            projection_length: 4.0e-6,
            reference_pressure: EXAMPLE_PRESSURE,
            pressure: EXAMPLE_PRESSURE,
            area_modulus: 0.0,
            adhesion_energy: 0.0,
            series_stiffness: 0.0,
            tier: Tier::Auto,
            error_budget: 1.0e-3,
            piezo_joint: String::new(),
            deflection_joint: "deflection".into(),
            piezo_zero: 0.0,
            piezo_sign: 1.0,
            pressure_offset: 0.0,
            pressure_tolerance: 1.0e-3,
            pressure_time_constant: 0.0,
            input_qos: InputQos::Reliable,
            record: String::new(),
            hardware_id: String::new(),
            events: EventParams::default(),
            sigmas: Sigmas::default(),
        }
    }
}

/// Which entries of a params file apply to the reader.
#[derive(Clone, Debug)]
pub enum Reader<'a> {
    /// The CLI is no node: it takes the first entry whatever its key.
    Cli,
    /// A node takes `/**`, its fully qualified name, and its bare name when in
    /// the root namespace, in that order (later ones win), as rcl does.
    Node { namespace: &'a str, name: &'a str },
}

impl Reader<'_> {
    /// The node keys that apply to this reader, least specific first (a
    /// later entry's values win): `/**`, `/**/NAME`, `/NS/NAME` and, in the
    /// root namespace only, the bare `NAME`. Empty for the CLI (it takes the
    /// first entry, whatever its key).
    pub fn node_keys(&self) -> Vec<String> {
        match self {
            Reader::Cli => Vec::new(),
            Reader::Node { namespace, name } => {
                let ns = namespace.trim_end_matches('/');
                let mut keys = vec![
                    "/**".to_string(),
                    format!("/**/{name}"),
                    format!("{ns}/{name}"),
                ];
                if ns.is_empty() {
                    keys.push(name.to_string());
                }
                keys
            }
        }
    }

    /// The `ros__parameters` mappings of a params file that apply to this
    /// reader, in the order their values take effect (see
    /// [`Reader::node_keys`]). The one place that matches node keys.
    pub fn entries<'d>(
        &self,
        doc: &'d serde_yaml_ng::Value,
    ) -> Result<Vec<&'d serde_yaml_ng::Mapping>, ParamError> {
        let top = doc
            .as_mapping()
            .ok_or_else(|| ParamError::File("top level must be a mapping of node names".into()))?;
        let entries: Vec<&serde_yaml_ng::Value> = match self {
            Reader::Cli => top.iter().next().map(|(_, v)| v).into_iter().collect(),
            Reader::Node { .. } => self
                .node_keys()
                .iter()
                .filter_map(|k| top.get(serde_yaml_ng::Value::String(k.clone())))
                .collect(),
        };
        entries
            .into_iter()
            .map(|entry| {
                entry
                    .get("ros__parameters")
                    .ok_or_else(|| ParamError::File("node entry has no ros__parameters".into()))?
                    .as_mapping()
                    .ok_or_else(|| ParamError::File("ros__parameters must be a mapping".into()))
            })
            .collect()
    }
}

impl Params {
    /// Reads a ROS 2 params file.
    pub fn load(path: &Path, reader: Reader<'_>) -> Result<Params, ParamError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ParamError::File(format!("cannot read {}: {e}", path.display())))?;
        Params::from_yaml(&text, reader)
            .map_err(|e| ParamError::File(format!("{}: {e}", path.display())))
    }

    /// Parses a ROS 2 params file's text; keys not given keep their defaults.
    pub fn from_yaml(text: &str, reader: Reader<'_>) -> Result<Params, ParamError> {
        let doc: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(text).map_err(|e| ParamError::File(e.to_string()))?;
        let mut params = Params::default();
        for map in reader.entries(&doc)? {
            for (k, v) in map {
                let name = k
                    .as_str()
                    .ok_or_else(|| ParamError::File("parameter names must be strings".into()))?;
                // Every ROS 2 node has it; lab params files carry it. No scene
                // parameter: the node reads it, the model has no clock.
                if name == "use_sim_time" {
                    continue;
                }
                let value = match v {
                    serde_yaml_ng::Value::Bool(b) => ParamValue::Bool(*b),
                    serde_yaml_ng::Value::Number(n) if n.is_i64() => {
                        ParamValue::Integer(n.as_i64().unwrap_or_default())
                    }
                    serde_yaml_ng::Value::Number(n) => {
                        ParamValue::Double(n.as_f64().unwrap_or(f64::NAN))
                    }
                    serde_yaml_ng::Value::String(s) => ParamValue::String(s.clone()),
                    other => {
                        return Err(ParamError::invalid(
                            name,
                            format!("{other:?}"),
                            "must be a number or a string",
                        ))
                    }
                };
                params.set_unchecked(name, value)?;
            }
        }
        params.validate()?;
        Ok(params)
    }

    /// All parameters as a ROS 2 params file for `node` (what the node
    /// stores in its recordings; the CLI and the node read it back).
    /// Numbers keep all their digits and read as floats under YAML 1.1 and
    /// 1.2 alike (a dot in the mantissa, a signed exponent).
    pub fn to_yaml(&self, node: &str) -> String {
        let mut out = format!("{node}:\n  ros__parameters:\n");
        for spec in PARAMS {
            let value = match self
                .get(spec.name)
                .expect("every listed parameter has a value")
            {
                ParamValue::Double(x) => yaml_float(x),
                ParamValue::String(s) => format!("{s:?}"),
                ParamValue::Bool(b) => b.to_string(),
                ParamValue::Integer(i) => i.to_string(),
            };
            out.push_str(&format!("    {}: {value}\n", spec.name));
        }
        out
    }

    /// The value of one parameter, typed as declared.
    pub fn get(&self, name: &str) -> Result<ParamValue, ParamError> {
        use ParamValue::{Double as D, String as S};
        Ok(match name {
            "contact" => S(self.contact.as_str().into()),
            "pipette_radius" => D(self.pipette_radius),
            "cell_radius" => D(self.cell_radius),
            "contact_radius" => D(self.contact_radius),
            "projection_length" => D(self.projection_length),
            "reference_pressure" => D(self.reference_pressure),
            "pressure" => D(self.pressure),
            "area_modulus" => D(self.area_modulus),
            "adhesion_energy" => D(self.adhesion_energy),
            "series_stiffness" => D(self.series_stiffness),
            "tier" => S(self.tier.as_str().into()),
            "error_budget" => D(self.error_budget),
            "piezo_joint" => S(self.piezo_joint.clone()),
            "deflection_joint" => S(self.deflection_joint.clone()),
            "piezo_zero" => D(self.piezo_zero),
            "piezo_sign" => D(self.piezo_sign),
            "pressure_offset" => D(self.pressure_offset),
            "pressure_tolerance" => D(self.pressure_tolerance),
            "pressure_time_constant" => D(self.pressure_time_constant),
            "input_qos" => S(self.input_qos.as_str().into()),
            "record" => S(self.record.clone()),
            "hardware_id" => S(self.hardware_id.clone()),
            "event_contact_threshold" => D(self.events.contact_threshold),
            "event_bond_threshold" => D(self.events.bond_threshold),
            "event_clamp_threshold" => D(self.events.clamp_threshold),
            "event_baseline_duration" => D(self.events.baseline_duration),
            "event_min_contact" => D(self.events.min_contact),
            "event_min_bond" => D(self.events.min_bond),
            "event_separation" => D(self.events.separation),
            "event_rupture_time" => D(self.events.rupture_time),
            "event_clamp_min_duration" => D(self.events.clamp_min_duration),
            _ => match Input::from_key(name) {
                Some(input) => D(self.sigmas.get(input)),
                None => return Err(ParamError::Unknown(name.to_string())),
            },
        })
    }

    /// Sets one parameter and validates the whole set; on error nothing changes.
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), ParamError> {
        let mut next = self.clone();
        next.set_unchecked(name, value)?;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Sets several parameters at once and validates the result (as ROS 2's
    /// set_parameters_atomically): either all take effect or none.
    pub fn set_many<'a>(
        &mut self,
        values: impl IntoIterator<Item = (&'a str, ParamValue)>,
    ) -> Result<(), ParamError> {
        let mut next = self.clone();
        for (name, value) in values {
            next.set_unchecked(name, value)?;
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    fn set_unchecked(&mut self, name: &str, value: ParamValue) -> Result<(), ParamError> {
        let spec = PARAMS
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        match spec.kind {
            ParamKind::Double => {
                let x = match value {
                    ParamValue::Double(x) => x,
                    ParamValue::Integer(i) => i as f64,
                    other => return Err(ParamError::invalid(name, other, "must be a number")),
                };
                let slot = match name {
                    "pipette_radius" => &mut self.pipette_radius,
                    "cell_radius" => &mut self.cell_radius,
                    "contact_radius" => &mut self.contact_radius,
                    "projection_length" => &mut self.projection_length,
                    "reference_pressure" => &mut self.reference_pressure,
                    "pressure" => &mut self.pressure,
                    "area_modulus" => &mut self.area_modulus,
                    "adhesion_energy" => &mut self.adhesion_energy,
                    "series_stiffness" => &mut self.series_stiffness,
                    "error_budget" => &mut self.error_budget,
                    "piezo_zero" => &mut self.piezo_zero,
                    "piezo_sign" => &mut self.piezo_sign,
                    "pressure_offset" => &mut self.pressure_offset,
                    "pressure_tolerance" => &mut self.pressure_tolerance,
                    "event_contact_threshold" => &mut self.events.contact_threshold,
                    "event_bond_threshold" => &mut self.events.bond_threshold,
                    "event_clamp_threshold" => &mut self.events.clamp_threshold,
                    "event_baseline_duration" => &mut self.events.baseline_duration,
                    "event_min_contact" => &mut self.events.min_contact,
                    "event_min_bond" => &mut self.events.min_bond,
                    "event_separation" => &mut self.events.separation,
                    "event_rupture_time" => &mut self.events.rupture_time,
                    "event_clamp_min_duration" => &mut self.events.clamp_min_duration,
                    "pressure_time_constant" => &mut self.pressure_time_constant,
                    _ => match Input::from_key(name) {
                        Some(input) => self.sigmas.slot_mut(input),
                        None => unreachable!("every double parameter has a slot"),
                    },
                };
                *slot = x;
            }
            ParamKind::String => {
                let s = match value {
                    ParamValue::String(s) => s,
                    other => return Err(ParamError::invalid(name, other, "must be a string")),
                };
                match name {
                    "contact" => {
                        self.contact = match s.as_str() {
                            "fixed" => Contact::Fixed,
                            "free" => Contact::Free,
                            _ => return Err(ParamError::invalid(name, s, "must be fixed or free")),
                        }
                    }
                    "tier" => self.tier = s.parse()?,
                    "input_qos" => self.input_qos = s.parse()?,
                    "piezo_joint" => self.piezo_joint = s,
                    "deflection_joint" => self.deflection_joint = s,
                    "record" => self.record = s,
                    "hardware_id" => self.hardware_id = s,
                    _ => unreachable!("every string parameter has a slot"),
                }
            }
        }
        Ok(())
    }

    /// The reference-state pressure: `reference_pressure`, or `pressure` when 0.
    pub fn reference_pressure(&self) -> f64 {
        if self.reference_pressure == 0.0 {
            self.pressure
        } else {
            self.reference_pressure
        }
    }

    /// Checks every physical limit; the message names the quantity, its value
    /// and the limit it breaks.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ParamError::invalid(name, x, "must be finite and > 0"))
            }
        };
        let non_negative = |name: &str, x: f64| {
            if x.is_finite() && x >= 0.0 {
                Ok(())
            } else {
                Err(ParamError::invalid(
                    name,
                    x,
                    "must be finite and >= 0 (0 = off)",
                ))
            }
        };
        positive("pipette_radius", self.pipette_radius)?;
        positive("cell_radius", self.cell_radius)?;
        non_negative("contact_radius", self.contact_radius)?;
        positive("projection_length", self.projection_length)?;
        positive("pressure", self.pressure)?;
        non_negative("reference_pressure", self.reference_pressure)?;
        non_negative("area_modulus", self.area_modulus)?;
        non_negative("adhesion_energy", self.adhesion_energy)?;
        non_negative("series_stiffness", self.series_stiffness)?;
        non_negative("pressure_offset", self.pressure_offset.abs())?;
        positive("error_budget", self.error_budget)?;
        non_negative("pressure_tolerance", self.pressure_tolerance)?;
        non_negative("pressure_time_constant", self.pressure_time_constant)?;
        if !self.piezo_zero.is_finite() {
            return Err(ParamError::invalid(
                "piezo_zero",
                self.piezo_zero,
                "must be finite",
            ));
        }
        if self.piezo_sign != 1.0 && self.piezo_sign != -1.0 {
            return Err(ParamError::invalid(
                "piezo_sign",
                self.piezo_sign,
                "must be +1 or -1",
            ));
        }
        if self.pipette_radius >= self.cell_radius {
            return Err(ParamError::invalid(
                "pipette_radius",
                self.pipette_radius,
                format!("must be < cell_radius = {:e} m", self.cell_radius),
            ));
        }
        if self.contact_radius >= self.cell_radius {
            return Err(ParamError::invalid(
                "contact_radius",
                self.contact_radius,
                format!("must be < cell_radius = {:e} m", self.cell_radius),
            ));
        }
        if self.contact == Contact::Fixed && self.contact_radius <= 0.0 {
            return Err(ParamError::invalid(
                "contact_radius",
                self.contact_radius,
                "must be > 0 with fixed contact (a glued disk has a size)",
            ));
        }
        if self.projection_length < self.pipette_radius {
            return Err(ParamError::invalid(
                "projection_length",
                self.projection_length,
                format!(
                    "must be >= pipette_radius = {:e} m (the projection's hemispherical cap)",
                    self.pipette_radius
                ),
            ));
        }
        self.validate_events()?;
        self.validate_sigmas()?;
        if self.adhesion_energy > 0.0 && self.contact == Contact::Fixed {
            return Err(ParamError::invalid(
                "adhesion_energy",
                self.adhesion_energy,
                "needs contact: free (a fixed contact is glued, its radius does not follow adhesion)",
            ));
        }
        Ok(())
    }

    /// The uncertainties: finite and >= 0; a sigma of an option only with the
    /// option on (the derivative in K_A, gamma or k at 0 is that of another
    /// model), of the contact radius only with a contact of a size (at a
    /// point contact the reference geometry is even in Rc: no linear term).
    fn validate_sigmas(&self) -> Result<(), ParamError> {
        for input in Input::ALL {
            let x = self.sigmas.get(input);
            let key = format!("{}_sigma", input.name());
            if !(x.is_finite() && x >= 0.0) {
                return Err(ParamError::invalid(
                    &key,
                    x,
                    "must be finite and >= 0 (0 = not given)",
                ));
            }
            if x == 0.0 {
                continue;
            }
            let (value, what) = match input {
                Input::AreaModulus => (self.area_modulus, "area_modulus"),
                Input::AdhesionEnergy => (self.adhesion_energy, "adhesion_energy"),
                Input::SeriesStiffness => (self.series_stiffness, "series_stiffness"),
                Input::ContactRadius => (self.contact_radius, "contact_radius"),
                _ => continue,
            };
            if !(value > 0.0) {
                return Err(ParamError::invalid(
                    &key,
                    x,
                    format!("needs {what} > 0 (the uncertainty of an input that is off)"),
                ));
            }
        }
        Ok(())
    }

    /// The contact-event detector's limits: thresholds finite and > 0 (in
    /// units of the noise), durations finite and >= 0 (the baseline, the
    /// separation and the rupture time > 0), at most an hour.
    fn validate_events(&self) -> Result<(), ParamError> {
        let e = &self.events;
        for (name, x) in [
            ("event_contact_threshold", e.contact_threshold),
            ("event_bond_threshold", e.bond_threshold),
            ("event_clamp_threshold", e.clamp_threshold),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(ParamError::invalid(
                    name,
                    x,
                    "must be finite and > 0 (a threshold in units of the baseline noise)",
                ));
            }
        }
        for (name, x, zero_ok) in [
            ("event_baseline_duration", e.baseline_duration, false),
            ("event_min_contact", e.min_contact, true),
            ("event_min_bond", e.min_bond, true),
            ("event_separation", e.separation, false),
            ("event_rupture_time", e.rupture_time, false),
            ("event_clamp_min_duration", e.clamp_min_duration, true),
        ] {
            let ok = x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0)) && x <= 3600.0;
            if !ok {
                let limit = if zero_ok { ">= 0" } else { "> 0" };
                return Err(ParamError::invalid(
                    name,
                    x,
                    format!("must be a duration {limit} and <= 3600 s"),
                ));
            }
        }
        Ok(())
    }

    /// The geometry of the cell in its reference state.
    pub fn cell(&self) -> Cell {
        Cell {
            pipette_radius: self.pipette_radius,
            cell_radius: self.cell_radius,
            contact_radius: self.contact_radius,
            projection_length: self.projection_length,
        }
    }

    /// The physics the model needs, at the current `pressure`.
    pub fn model_scene(&self) -> ModelScene {
        ModelScene {
            cell: self.cell(),
            contact: self.contact,
            reference_pressure: self.reference_pressure(),
            area_modulus: self.area_modulus,
            adhesion_energy: self.adhesion_energy,
            series_stiffness: self.series_stiffness,
        }
    }
}

/// `x` in a form every YAML reader takes for a float: 2.4516625e+2, 1.0e-6.
fn yaml_float(x: f64) -> String {
    let s = format!("{x:e}");
    let (mantissa, exponent) = s.split_once('e').expect("{:e} has an exponent");
    let mantissa = if mantissa.contains('.') {
        mantissa.to_string()
    } else {
        format!("{mantissa}.0")
    };
    let exponent = if exponent.starts_with('-') {
        exponent.to_string()
    } else {
        format!("+{exponent}")
    };
    format!("{mantissa}e{exponent}")
}

/// One measured input with an uncertainty: its scene key is `<name>_sigma`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Input {
    PipetteRadius,
    CellRadius,
    ContactRadius,
    ProjectionLength,
    Pressure,
    AreaModulus,
    AdhesionEnergy,
    SeriesStiffness,
    PiezoZero,
    LengthScale,
}

impl Input {
    pub const ALL: [Input; 10] = [
        Input::PipetteRadius,
        Input::CellRadius,
        Input::ContactRadius,
        Input::ProjectionLength,
        Input::Pressure,
        Input::AreaModulus,
        Input::AdhesionEnergy,
        Input::SeriesStiffness,
        Input::PiezoZero,
        Input::LengthScale,
    ];

    /// The input's name (its scene key without `_sigma`, the key of the
    /// budget in `bfp solve --json`).
    pub fn name(self) -> &'static str {
        match self {
            Input::PipetteRadius => "pipette_radius",
            Input::CellRadius => "cell_radius",
            Input::ContactRadius => "contact_radius",
            Input::ProjectionLength => "projection_length",
            Input::Pressure => "pressure",
            Input::AreaModulus => "area_modulus",
            Input::AdhesionEnergy => "adhesion_energy",
            Input::SeriesStiffness => "series_stiffness",
            Input::PiezoZero => "piezo_zero",
            Input::LengthScale => "length_scale",
        }
    }

    /// The input of scene key `<name>_sigma`.
    pub fn from_key(key: &str) -> Option<Input> {
        let name = key.strip_suffix("_sigma")?;
        Input::ALL.into_iter().find(|i| i.name() == name)
    }
}

/// The 1-sigma uncertainties of the measured inputs (scene keys `*_sigma`),
/// SI; 0 = not given. `pressure` is an offset common to every reading (it
/// moves `reference_pressure` and the measured suction together);
/// `length_scale` is relative (the video's micrometres per pixel: one error
/// moving Rp, R0, Rc and Lp0 together, the one correlated input).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sigmas {
    pub pipette_radius: f64,
    pub cell_radius: f64,
    pub contact_radius: f64,
    pub projection_length: f64,
    pub pressure: f64,
    pub area_modulus: f64,
    pub adhesion_energy: f64,
    pub series_stiffness: f64,
    pub piezo_zero: f64,
    pub length_scale: f64,
}

impl Sigmas {
    pub fn get(&self, input: Input) -> f64 {
        *self.slot(input)
    }

    fn slot(&self, input: Input) -> &f64 {
        match input {
            Input::PipetteRadius => &self.pipette_radius,
            Input::CellRadius => &self.cell_radius,
            Input::ContactRadius => &self.contact_radius,
            Input::ProjectionLength => &self.projection_length,
            Input::Pressure => &self.pressure,
            Input::AreaModulus => &self.area_modulus,
            Input::AdhesionEnergy => &self.adhesion_energy,
            Input::SeriesStiffness => &self.series_stiffness,
            Input::PiezoZero => &self.piezo_zero,
            Input::LengthScale => &self.length_scale,
        }
    }

    pub fn slot_mut(&mut self, input: Input) -> &mut f64 {
        match input {
            Input::PipetteRadius => &mut self.pipette_radius,
            Input::CellRadius => &mut self.cell_radius,
            Input::ContactRadius => &mut self.contact_radius,
            Input::ProjectionLength => &mut self.projection_length,
            Input::Pressure => &mut self.pressure,
            Input::AreaModulus => &mut self.area_modulus,
            Input::AdhesionEnergy => &mut self.adhesion_energy,
            Input::SeriesStiffness => &mut self.series_stiffness,
            Input::PiezoZero => &mut self.piezo_zero,
            Input::LengthScale => &mut self.length_scale,
        }
    }

    /// The inputs with a sigma, in [`Input::ALL`] order.
    pub fn given(&self) -> impl Iterator<Item = (Input, f64)> + '_ {
        Input::ALL
            .into_iter()
            .map(|i| (i, self.get(i)))
            .filter(|&(_, s)| s > 0.0)
    }

    /// Whether any sigma is set.
    pub fn any(&self) -> bool {
        self.given().next().is_some()
    }
}
