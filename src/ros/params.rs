//! The node's parameters: loading them from params files and `-p` rules,
//! and what the six `rcl_interfaces` parameter services answer, all in
//! terms of [`scene::Params`](crate::scene::Params), which validates every
//! value (a refused value keeps the old set and says why).
//!
//! Why the node serves the parameter services itself: ros2-client 0.12.1 has
//! per-parameter `NodeOptions::parameter_validator` / `parameter_set_action`
//! callbacks, but its `describe_parameters` answers
//! "(description missing, not implemented)" for every parameter and its
//! `set_parameters_atomically` validates each value alone (a cell radius and
//! a pipette radius that are only valid together would be refused). The
//! parameters are still declared in `NodeOptions` (the node's own store
//! mirrors them and publishes `/parameter_events`), with
//! `start_parameter_services(false)`; the node's services answer from
//! [`Params`] with the descriptions of [`PARAMS`].

use std::path::{Path, PathBuf};

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::ListParametersResult;
use ros2_client::ParameterValue;
use serde_yaml_ng::{Mapping, Value};

use crate::ros::args::Names;
use crate::scene::{ParamKind, ParamValue, Params, Reader, PARAMS};

/// The built-in ROS parameter every node has; kept beside [`Params`].
pub const USE_SIM_TIME: &str = "use_sim_time";

/// The one scene parameter that cannot change once the node runs.
pub const INPUT_QOS: &str = "input_qos";

/// The node's own parameter (read-only): go straight to the lifecycle's
/// active state at start (true), or wait unconfigured for a `configure`.
pub const AUTOSTART: &str = "autostart";

/// A true/false of a params file or a `-p` rule.
fn boolean(v: &Value) -> Option<bool> {
    match v {
        Value::Bool(b) => Some(*b),
        Value::String(s) => match s.as_str() {
            "true" | "True" | "TRUE" => Some(true),
            "false" | "False" | "FALSE" => Some(false),
            _ => None,
        },
        _ => None,
    }
}

/// Parameters as loaded at start.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    pub params: Params,
    pub use_sim_time: bool,
    /// [`AUTOSTART`], default true.
    pub autostart: bool,
}

/// Reads the params files (in order; later files override earlier ones) and
/// applies the `-p` rules and `--record` on top. Without any file: the
/// built-in default scene. The entries of a file that apply to the node are
/// those [`Reader::entries`] finds (`/**`, `/**/NAME`, `/NS/NAME`, or `NAME`
/// in the root namespace). `use_sim_time` may appear in a file or a rule (it
/// is no scene parameter).
pub fn load(
    files: &[PathBuf],
    overrides: &[(String, String)],
    record: Option<&Path>,
    names: &Names,
) -> Result<Loaded, String> {
    let reader = Reader::Node {
        namespace: &names.namespace,
        name: &names.node,
    };
    let mut use_sim_time = false;
    let mut autostart = true;
    // The entries that apply, file after file, merged into one `/**` entry
    // (later values win), then read as one parameter set.
    let mut merged = Mapping::new();
    for file in files {
        let shown = || file.display();
        let text = std::fs::read_to_string(file)
            .map_err(|e| format!("params file {}: cannot read it: {e}", shown()))?;
        let doc: Value =
            serde_yaml_ng::from_str(&text).map_err(|e| format!("params file {}: {e}", shown()))?;
        for entry in reader
            .entries(&doc)
            .map_err(|e| format!("{}: {e}", shown()))?
        {
            for (k, v) in entry {
                if let Some(name @ (USE_SIM_TIME | AUTOSTART)) = k.as_str() {
                    let b = boolean(v).ok_or_else(|| {
                        format!("params file {}: {name} must be true or false", shown())
                    })?;
                    if name == USE_SIM_TIME {
                        use_sim_time = b;
                    } else {
                        autostart = b;
                    }
                } else {
                    merged.insert(k.clone(), v.clone());
                }
            }
        }
    }
    let mut params = if files.is_empty() {
        Params::default()
    } else {
        let mut entry = Mapping::new();
        entry.insert(Value::from("ros__parameters"), Value::Mapping(merged));
        let mut top = Mapping::new();
        top.insert(Value::from("/**"), Value::Mapping(entry));
        let text = serde_yaml_ng::to_string(&Value::Mapping(top)).map_err(|e| e.to_string())?;
        let shown: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        let what = if files.len() == 1 {
            "params file"
        } else {
            "params files"
        };
        Params::from_yaml(&text, Reader::Cli)
            .map_err(|e| format!("{what} {}: {e}", shown.join(", ")))?
    };
    let mut values = Vec::new();
    for (name, text) in overrides {
        if name == USE_SIM_TIME || name == AUTOSTART {
            let b = boolean(&Value::String(text.trim().to_string()))
                .ok_or_else(|| format!("-p {name}:={text}: must be true or false"))?;
            if name == USE_SIM_TIME {
                use_sim_time = b;
            } else {
                autostart = b;
            }
            continue;
        }
        values.push((name.as_str(), value_from_text(name, text)?));
    }
    if let Some(path) = record {
        values.push(("record", ParamValue::String(path.display().to_string())));
    }
    params
        .set_many(values)
        .map_err(|e| format!("command line: {e}"))?;
    Ok(Loaded {
        params,
        use_sim_time,
        autostart,
    })
}

/// The value of a `-p name:=text` rule, typed as the parameter is declared
/// (the text is YAML, as rcl reads it; a string parameter takes the text as
/// written unless it is a quoted YAML string).
pub fn value_from_text(name: &str, text: &str) -> Result<ParamValue, String> {
    let spec = PARAMS.iter().find(|s| s.name == name).ok_or_else(|| {
        let known: Vec<&str> = PARAMS.iter().map(|s| s.name).collect();
        format!(
            "-p {name}:={text}: unknown parameter {name:?} (known: {}, use_sim_time, autostart)",
            known.join(", ")
        )
    })?;
    let yaml: Value = serde_yaml_ng::from_str(text).unwrap_or(Value::String(text.to_string()));
    match spec.kind {
        ParamKind::String => Ok(ParamValue::String(match yaml {
            Value::String(s) => s,
            Value::Null => String::new(),
            _ => text.to_string(),
        })),
        ParamKind::Double => match yaml {
            Value::Number(n) if n.is_i64() => Ok(ParamValue::Integer(n.as_i64().unwrap_or(0))),
            Value::Number(n) => Ok(ParamValue::Double(n.as_f64().unwrap_or(f64::NAN))),
            _ => Err(format!("-p {name}:={text}: {name} must be a number")),
        },
    }
}

/// The package of the parameter services' types.
pub const RCL_INTERFACES: &str = "rcl_interfaces";

/// One of the six parameter services every ROS 2 node serves: its name
/// under the node's fully qualified name and its `rcl_interfaces` type. The
/// node's servers and `bfp param`'s clients both take them from here; the
/// message layouts are ros2-client's `rcl_interfaces` types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamService {
    pub name: &'static str,
    pub type_name: &'static str,
}

impl ParamService {
    /// Its fully qualified name on the node `node` (`/ns/name`).
    pub fn of(&self, node: &str) -> String {
        format!("{}/{}", node.trim_end_matches('/'), self.name)
    }
}

pub const GET_PARAMETERS: ParamService = ParamService {
    name: "get_parameters",
    type_name: "GetParameters",
};
pub const GET_PARAMETER_TYPES: ParamService = ParamService {
    name: "get_parameter_types",
    type_name: "GetParameterTypes",
};
pub const SET_PARAMETERS: ParamService = ParamService {
    name: "set_parameters",
    type_name: "SetParameters",
};
pub const SET_PARAMETERS_ATOMICALLY: ParamService = ParamService {
    name: "set_parameters_atomically",
    type_name: "SetParametersAtomically",
};
pub const LIST_PARAMETERS: ParamService = ParamService {
    name: "list_parameters",
    type_name: "ListParameters",
};
pub const DESCRIBE_PARAMETERS: ParamService = ParamService {
    name: "describe_parameters",
    type_name: "DescribeParameters",
};

/// The type bfp_force_node declares `name` with: `Some(DOUBLE | STRING |
/// BOOL)` ([`raw::ParameterType`]), None for a name it does not have.
pub fn declared_type(name: &str) -> Option<u8> {
    if name == USE_SIM_TIME || name == AUTOSTART {
        return Some(raw::ParameterType::BOOL);
    }
    PARAMS
        .iter()
        .find(|s| s.name == name)
        .map(|s| match s.kind {
            ParamKind::Double => raw::ParameterType::DOUBLE,
            ParamKind::String => raw::ParameterType::STRING,
        })
}

/// The value `text` of a `bfp param set NAME=TEXT`. First as `ros2 param
/// set` reads it: YAML, a boolean, an integer, a double, or a flat list of
/// one of them; a quoted string is the string inside; anything else the
/// text as written. Then as bfp_force_node declares `name`, where it is
/// one of its parameters: a double parameter takes an integer as a double
/// (`pressure=300` sends 300.0), a string parameter takes the text as
/// written unless it is quoted (`piezo_joint=123` sends "123"), as `-p`
/// rules do. A value of another type goes as read, and the node refuses it
/// with its reason.
pub fn value_for(name: &str, text: &str) -> ParameterValue {
    let yaml: Value = serde_yaml_ng::from_str(text).unwrap_or(Value::String(text.to_string()));
    match (declared_type(name), yaml) {
        (Some(raw::ParameterType::STRING), Value::String(s)) => ParameterValue::String(s),
        (Some(raw::ParameterType::STRING), Value::Null) => ParameterValue::String(String::new()),
        (Some(raw::ParameterType::STRING), _) => ParameterValue::String(text.to_string()),
        (Some(raw::ParameterType::DOUBLE), Value::Number(n)) => {
            ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN))
        }
        (_, yaml) => as_ros2_param_set_reads(&yaml, text),
    }
}

/// A YAML value as `ros2 param set` types it (ros2param's
/// `get_parameter_value`).
fn as_ros2_param_set_reads(yaml: &Value, text: &str) -> ParameterValue {
    fn number(n: &serde_yaml_ng::Number) -> ParameterValue {
        match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        }
    }
    match yaml {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => number(n),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            let all = |f: fn(&Value) -> bool| items.iter().all(f);
            if all(|v| v.is_bool()) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if all(|v| v.is_i64()) {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if all(|v| v.is_f64()) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if all(|v| v.is_string()) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|v| v.as_str().map(str::to_string))
                        .collect(),
                )
            } else {
                ParameterValue::String(text.to_string())
            }
        }
        _ => ParameterValue::String(text.to_string()),
    }
}

/// A [`ParamValue`] as a ROS parameter value.
pub fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
    }
}

/// A ROS parameter value for parameter `name`, or why it cannot be one.
pub fn from_ros(name: &str, v: &ParameterValue) -> Result<ParamValue, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::NotSet => {
            return Err(format!(
                "parameter {name} cannot be undeclared (bfp_force_node's parameters are fixed)"
            ))
        }
        other => {
            return Err(format!(
                "parameter {name}: an array ({:?}) is not a value this parameter takes",
                other.to_parameter_type()
            ))
        }
    })
}

/// The current value of every parameter of `PARAMS` (declared type: a
/// double stays a double even if it was set from an integer).
pub fn declared_values(params: &Params) -> Vec<(&'static str, ParameterValue)> {
    PARAMS
        .iter()
        .map(|s| {
            let v = params
                .get(s.name)
                .expect("every listed parameter has a value");
            (s.name, to_ros(&v))
        })
        .collect()
}

/// Answers of the parameter services, from the parameters in force.
pub struct ParamView<'a> {
    pub params: &'a Params,
    pub use_sim_time: bool,
    pub autostart: bool,
}

impl ParamView<'_> {
    /// The value of `name`, `NotSet` for a name the node does not have.
    pub fn value(&self, name: &str) -> ParameterValue {
        if name == USE_SIM_TIME {
            return ParameterValue::Boolean(self.use_sim_time);
        }
        if name == AUTOSTART {
            return ParameterValue::Boolean(self.autostart);
        }
        match self.params.get(name) {
            Ok(v) => to_ros(&v),
            Err(_) => ParameterValue::NotSet,
        }
    }

    /// `GetParameters`.
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names.iter().map(|n| self.value(n).into()).collect()
    }

    /// `GetParameterTypes`.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| ParameterValue::to_parameter_type_raw(&self.value(n)))
            .collect()
    }

    /// `ListParameters` (rclcpp's rules: no prefix = every name with fewer
    /// than `depth` dots, depth 0 = any; else names equal to a prefix or under
    /// `prefix.`). The names here have no dots.
    pub fn list(&self, prefixes: &[String], _depth: u64) -> ListParametersResult {
        let mut names: Vec<String> = PARAMS.iter().map(|s| s.name.to_string()).collect();
        names.push(USE_SIM_TIME.to_string());
        names.push(AUTOSTART.to_string());
        names.sort();
        if !prefixes.is_empty() {
            names.retain(|n| {
                prefixes
                    .iter()
                    .any(|p| n == p || n.starts_with(&format!("{p}.")))
            });
        }
        ListParametersResult {
            names,
            prefixes: Vec::new(),
        }
    }

    /// `DescribeParameters`: type, description and constraints of each name.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names.iter().map(|n| self.descriptor(n)).collect()
    }

    fn descriptor(&self, name: &str) -> raw::ParameterDescriptor {
        let ty = ParameterValue::to_parameter_type_raw(&self.value(name));
        let (description, constraints) = if name == USE_SIM_TIME {
            (
                "built-in ROS parameter: true = the node's clock is /clock \
                 (rosgraph_msgs/msg/Clock; 0 until the first), which stamps stiffness, \
                 diagnostics, transition events and recording log times and paces the 1 Hz \
                 reports; estimates keep their input's stamp either way",
                "",
            )
        } else if name == AUTOSTART {
            (
                "true = the node goes through configure and activate at start; false = it \
                 starts unconfigured and waits for lifecycle transitions (~/change_state)",
                "read-only once the node runs (set it in the params file or with -p)",
            )
        } else if let Some(spec) = PARAMS.iter().find(|s| s.name == name) {
            (spec.description, constraints(name))
        } else {
            ("unknown parameter", "")
        };
        raw::ParameterDescriptor {
            name: name.to_string(),
            r#type: ty,
            description: description.to_string(),
            additional_constraints: constraints.to_string(),
            read_only: name == INPUT_QOS || name == AUTOSTART,
            dynamic_typing: false,
            floating_point_range: range(name)
                .map(|(from_value, to_value, step)| raw::FloatingPointRange {
                    from_value,
                    to_value,
                    step,
                })
                .into_iter()
                .collect(),
            integer_range: Vec::new(),
        }
    }
}

/// The interval `[from, to]` (with `step`, 0 = any value) a double
/// parameter's value lies in by the scene rules, as a ROS
/// `FloatingPointRange` shows it (`ros2 param describe`, rqt). A bound that
/// is strict (a radius > 0) is the smallest positive double. Limits that
/// depend on another parameter (pipette_radius < cell_radius) are in the
/// constraints text only.
pub fn range(name: &str) -> Option<(f64, f64, f64)> {
    const POSITIVE: (f64, f64, f64) = (f64::MIN_POSITIVE, f64::MAX, 0.0);
    const NON_NEGATIVE: (f64, f64, f64) = (0.0, f64::MAX, 0.0);
    Some(match name {
        "pipette_radius" | "cell_radius" | "projection_length" | "pressure" | "error_budget" => {
            POSITIVE
        }
        "contact_radius"
        | "reference_pressure"
        | "area_modulus"
        | "adhesion_energy"
        | "series_stiffness"
        | "pressure_tolerance"
        | "pressure_time_constant" => NON_NEGATIVE,
        "piezo_zero" | "pressure_offset" => (-f64::MAX, f64::MAX, 0.0),
        "piezo_sign" => (-1.0, 1.0, 2.0),
        "event_contact_threshold" | "event_bond_threshold" | "event_clamp_threshold" => POSITIVE,
        "event_baseline_duration" | "event_separation" | "event_rupture_time" => {
            (f64::MIN_POSITIVE, 3600.0, 0.0)
        }
        "event_min_contact" | "event_min_bond" | "event_clamp_min_duration" => (0.0, 3600.0, 0.0),
        n if n.ends_with("_sigma") => NON_NEGATIVE,
        _ => return None,
    })
}

/// Refuses a value outside [`range`], naming the range (before the scene
/// rules judge it: the same reason `ros2 param describe` shows).
fn check_range(name: &str, v: &ParamValue) -> Result<(), String> {
    let x = match v {
        ParamValue::Double(x) => *x,
        ParamValue::Integer(i) => *i as f64,
        _ => return Ok(()),
    };
    let Some((from, to, step)) = range(name) else {
        return Ok(());
    };
    let on_step = step == 0.0 || ((x - from) / step).fract() == 0.0;
    if x >= from && x <= to && on_step {
        return Ok(());
    }
    let shown = |b: f64| {
        if b == f64::MAX {
            "inf".to_string()
        } else if b == -f64::MAX {
            "-inf".to_string()
        } else if b == f64::MIN_POSITIVE {
            "0 (excluded)".to_string()
        } else {
            format!("{b}")
        }
    };
    let steps = if step > 0.0 {
        format!(" in steps of {step}")
    } else {
        String::new()
    };
    Err(format!(
        "parameter {name} = {x}: outside its range [{}, {}]{steps}",
        shown(from),
        shown(to)
    ))
}

/// The limits `Params::validate` enforces, in words, for `describe`.
fn constraints(name: &str) -> &'static str {
    match name {
        "contact" => "fixed or free",
        "pipette_radius" => "> 0 and < cell_radius",
        "cell_radius" => "> 0",
        "contact_radius" => ">= 0 and < cell_radius; > 0 with contact fixed",
        "projection_length" => ">= pipette_radius",
        "reference_pressure" => ">= 0 (0 = the pressure parameter)",
        "pressure" => "> 0",
        "area_modulus" | "series_stiffness" => ">= 0 (0 = off)",
        "adhesion_energy" => ">= 0 (0 = off); > 0 needs contact free",
        "tier" => "linear, table, exact or auto",
        "input_qos" => "reliable or sensor_data; read-only once the node runs (set it in the params file or with -p)",
        "error_budget" => "> 0",
        "piezo_sign" => "+1 or -1",
        "piezo_zero" | "pressure_offset" => "finite",
        "pressure_tolerance" => ">= 0",
        "pressure_time_constant" => ">= 0 (s; 0 = off)",
        "record" => "a file path the node can create, or empty (no recording)",
        "event_contact_threshold" | "event_bond_threshold" | "event_clamp_threshold" => {
            "> 0 (units of the baseline noise)"
        }
        "event_baseline_duration" | "event_separation" | "event_rupture_time" => "> 0 s, <= 3600 s",
        "event_min_contact" | "event_min_bond" | "event_clamp_min_duration" => ">= 0 s, <= 3600 s",
        _ => "",
    }
}

/// One change of a `SetParameters` or `SetParametersAtomically` request,
/// sorted into scene parameters and the built-in `use_sim_time`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Changes {
    pub scene: Vec<(String, ParamValue)>,
    pub use_sim_time: Option<bool>,
}

/// Sorts and converts the requested changes; the first unusable one is the error.
pub fn changes(requested: &[(String, ParameterValue)]) -> Result<Changes, String> {
    let mut out = Changes::default();
    for (name, value) in requested {
        if name == USE_SIM_TIME {
            match value {
                ParameterValue::Boolean(b) => out.use_sim_time = Some(*b),
                _ => return Err("parameter use_sim_time must be a boolean".into()),
            }
            continue;
        }
        if name == AUTOSTART {
            return Err(format!(
                "parameter {AUTOSTART} is read-only: it only matters at start; \
                 restart the node with -p {AUTOSTART}:=true|false"
            ));
        }
        if !PARAMS.iter().any(|s| s.name == name) {
            return Err(format!(
                "parameter {name:?} is not declared by bfp_force_node"
            ));
        }
        let v = from_ros(name, value)?;
        check_range(name, &v)?;
        out.scene.push((name.clone(), v));
    }
    Ok(out)
}

/// The parameter set that `changes` would give, validated as a whole, or
/// the reason it is refused (the current set is not touched). `input_qos`
/// is read-only at run time (as ROS 2's QoS overrides are): setting it to
/// another value is refused.
pub fn candidate(current: &Params, changes: &Changes) -> Result<Params, String> {
    let mut next = current.clone();
    next.set_many(changes.scene.iter().map(|(n, v)| (n.as_str(), v.clone())))
        .map_err(|e| e.to_string())?;
    if next.input_qos != current.input_qos {
        return Err(format!(
            "parameter {INPUT_QOS} is read-only: it sets the QoS of the input subscriptions \
             when they are created; restart the node with -p {INPUT_QOS}:={}",
            next.input_qos.as_str()
        ));
    }
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::args::{parse, Command};

    fn names(args: &[&str]) -> Names {
        match parse(args.iter().copied()).unwrap() {
            Command::Run(a) => Names::new(&a).unwrap(),
            _ => unreachable!(),
        }
    }

    fn tmp(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("bfp-params-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn defaults_files_overrides_and_sim_time() {
        let n = names(&[]);
        let l = load(&[], &[], None, &n).unwrap();
        assert_eq!(l.params, Params::default());
        let a = tmp(
            "a.yaml",
            "/**:\n  ros__parameters:\n    tier: exact\n    use_sim_time: true\n    pressure: 300.0\n",
        );
        let b = tmp(
            "b.yaml",
            "bfp_force_node:\n  ros__parameters:\n    pressure: 250.0\nother:\n  ros__parameters:\n    tier: bogus\n",
        );
        let l = load(
            std::slice::from_ref(&a),
            &[("pressure_offset".into(), "5".into())],
            Some(Path::new("r.mcap")),
            &n,
        )
        .unwrap();
        assert!(l.use_sim_time);
        assert_eq!(l.params.tier, crate::scene::Tier::Exact);
        assert_eq!(l.params.pressure, 300.0);
        assert_eq!(l.params.pressure_offset, 5.0);
        assert_eq!(l.params.record, "r.mcap");
        let l = load(&[a.clone(), b.clone()], &[], None, &n).unwrap();
        assert_eq!(
            (l.params.tier, l.params.pressure),
            (crate::scene::Tier::Exact, 250.0)
        );
        // In a namespace, the bare name no longer applies.
        let l = load(
            &[a, b.clone()],
            &[],
            None,
            &names(&["--ros-args", "-r", "__ns:=/rig"]),
        )
        .unwrap();
        assert_eq!(l.params.pressure, 300.0);
        // One file without use_sim_time.
        let l = load(std::slice::from_ref(&b), &[], None, &n).unwrap();
        assert_eq!(l.params.pressure, 250.0);
        assert!(!l.use_sim_time);
        assert!(l.autostart, "autostart defaults to true");
        let c = tmp("c.yaml", "/**:\n  ros__parameters:\n    autostart: false\n");
        assert!(
            !load(std::slice::from_ref(&c), &[], None, &n)
                .unwrap()
                .autostart
        );
        let l = load(&[c], &[("autostart".into(), "true".into())], None, &n).unwrap();
        assert!(l.autostart, "-p overrides the file");
    }

    #[test]
    fn refusals_say_why() {
        let n = names(&[]);
        let e = load(&[], &[("bogus".into(), "1".into())], None, &n).unwrap_err();
        assert!(e.contains("unknown parameter"), "{e}");
        let e = load(&[], &[("pressure".into(), "abc".into())], None, &n).unwrap_err();
        assert!(e.contains("must be a number"), "{e}");
        let e = load(&[], &[("pipette_radius".into(), "1e-5".into())], None, &n).unwrap_err();
        assert!(e.contains("cell_radius"), "{e}");
        let e = load(&[PathBuf::from("/nonexistent/x.yaml")], &[], None, &n).unwrap_err();
        assert!(e.contains("/nonexistent/x.yaml"), "{e}");
        let bad = tmp("bad.yaml", "/**:\n  ros__parameters:\n    tier: fast\n");
        let e = load(&[bad], &[], None, &n).unwrap_err();
        assert!(e.contains("bad.yaml") && e.contains("tier"), "{e}");
        let sim = tmp(
            "sim.yaml",
            "/**:\n  ros__parameters:\n    use_sim_time: 1\n",
        );
        let e = load(&[sim], &[], None, &n).unwrap_err();
        assert!(e.contains("use_sim_time must be true or false"), "{e}");
        assert_eq!(
            value_from_text("piezo_joint", "123").unwrap(),
            ParamValue::String("123".into())
        );
        assert_eq!(
            value_from_text("piezo_joint", "").unwrap(),
            ParamValue::String("".into())
        );
    }

    /// `bfp param set` values: YAML as `ros2 param set` reads it, then as
    /// the node declares the name.
    #[test]
    fn set_values_are_typed_as_declared() {
        use ParameterValue as V;
        assert_eq!(value_for("pressure", "300"), V::Double(300.0));
        assert_eq!(value_for("pipette_radius", "1.2e-6"), V::Double(1.2e-6));
        assert_eq!(value_for("piezo_zero", "-5"), V::Double(-5.0));
        // Not a number: sent as read, for the node to refuse with its reason.
        assert_eq!(value_for("pressure", "abc"), V::String("abc".into()));
        assert_eq!(value_for("piezo_joint", "123"), V::String("123".into()));
        assert_eq!(value_for("piezo_joint", "'x y'"), V::String("x y".into()));
        assert_eq!(value_for("record", ""), V::String("".into()));
        assert_eq!(value_for("tier", "exact"), V::String("exact".into()));
        assert_eq!(value_for("use_sim_time", "true"), V::Boolean(true));
        // Names the node does not have: as ros2 param set types them.
        assert_eq!(value_for("other", "5"), V::Integer(5));
        assert_eq!(value_for("other", "5.5"), V::Double(5.5));
        assert_eq!(value_for("other", "false"), V::Boolean(false));
        assert_eq!(value_for("other", "hello"), V::String("hello".into()));
        assert_eq!(value_for("other", "\"5\""), V::String("5".into()));
        assert_eq!(value_for("other", "[1, 2]"), V::IntegerArray(vec![1, 2]));
        assert_eq!(
            value_for("other", "[1.5, 2.5]"),
            V::DoubleArray(vec![1.5, 2.5])
        );
        assert_eq!(
            value_for("other", "[a, b]"),
            V::StringArray(vec!["a".into(), "b".into()])
        );
        assert_eq!(value_for("other", "[1, a]"), V::String("[1, a]".into()));
        assert_eq!(value_for("other", "{a: 1}"), V::String("{a: 1}".into()));
        assert_eq!(declared_type("nope"), None);
        assert_eq!(
            GET_PARAMETERS.of("/rig/bfp_force_node"),
            "/rig/bfp_force_node/get_parameters"
        );
    }

    /// The described ranges agree with the scene rules: the defaults lie
    /// inside, and a value just outside is refused by them too (the range
    /// is never the only guard), with the range named.
    #[test]
    fn ranges_agree_with_the_scene_rules() {
        let defaults = Params::default();
        for spec in PARAMS.iter().filter(|s| s.kind == ParamKind::Double) {
            let (from, to, _) =
                range(spec.name).unwrap_or_else(|| panic!("{} has no range", spec.name));
            let v = defaults.get(spec.name).unwrap();
            assert!(
                check_range(spec.name, &v).is_ok(),
                "{}: default {v} outside",
                spec.name
            );
            let below = if from == f64::MIN_POSITIVE {
                0.0
            } else if from == 0.0 {
                -1e-30
            } else {
                f64::NEG_INFINITY
            };
            let mut p = defaults.clone();
            assert!(
                p.set_many([(spec.name, ParamValue::Double(below))])
                    .is_err(),
                "{} = {below} passes the scene rules",
                spec.name
            );
            let e = changes(&[(spec.name.into(), ParameterValue::Double(below))]).unwrap_err();
            assert!(e.contains("outside its range"), "{e}");
            if to < f64::MAX {
                let mut p = defaults.clone();
                assert!(p
                    .set_many([(spec.name, ParamValue::Double(to * 1.5))])
                    .is_err());
            }
        }
        let e = changes(&[("piezo_sign".into(), ParameterValue::Double(0.0))]).unwrap_err();
        assert!(e.contains("[-1, 1] in steps of 2"), "{e}");
        assert!(changes(&[("piezo_sign".into(), ParameterValue::Integer(-1))]).is_ok());
        assert!(changes(&[("piezo_zero".into(), ParameterValue::Double(f64::NAN))]).is_err());
    }

    #[test]
    fn services_answer_from_params() {
        let params = Params::default();
        let view = ParamView {
            params: &params,
            use_sim_time: false,
            autostart: true,
        };
        let list = view.list(&[], 0);
        assert_eq!(list.names.len(), PARAMS.len() + 2);
        assert!(list.names.contains(&"use_sim_time".to_string()));
        assert!(list.names.contains(&"autostart".to_string()));
        let d = view.describe(&["autostart".into(), "use_sim_time".into()]);
        assert!(d[0].read_only && d[0].description.contains("unconfigured"));
        assert!(!d[1].read_only && d[1].description.contains("/clock"));
        let e = changes(&[("autostart".into(), ParameterValue::Boolean(false))]).unwrap_err();
        assert!(
            e.contains("read-only") && e.contains("-p autostart:="),
            "{e}"
        );
        let d = view.describe(&["tier".into(), "nope".into()]);
        assert_eq!(d[0].r#type, raw::ParameterType::STRING);
        assert!(d[0].description.contains("linear"));
        assert_eq!(d[1].r#type, raw::ParameterType::NOT_SET);
        assert_eq!(
            view.types(&["pressure".into()]),
            vec![raw::ParameterType::DOUBLE]
        );
        let c = changes(&[
            ("pressure".into(), ParameterValue::Integer(300)),
            ("use_sim_time".into(), ParameterValue::Boolean(true)),
        ])
        .unwrap();
        assert_eq!(c.use_sim_time, Some(true));
        assert_eq!(candidate(&params, &c).unwrap().pressure, 300.0);
        let bad = changes(&[("tier".into(), ParameterValue::String("fast".into()))]).unwrap();
        assert!(candidate(&params, &bad).unwrap_err().contains("tier"));
        assert!(changes(&[("x".into(), ParameterValue::Double(1.0))]).is_err());
        assert!(changes(&[("tier".into(), ParameterValue::NotSet)]).is_err());
        // Together valid, alone not: atomic sets judge the whole.
        let both = changes(&[
            ("cell_radius".into(), ParameterValue::Double(1.0e-6)),
            ("pipette_radius".into(), ParameterValue::Double(0.5e-6)),
            ("contact_radius".into(), ParameterValue::Double(0.25e-6)),
            ("projection_length".into(), ParameterValue::Double(1.0e-6)),
        ])
        .unwrap();
        assert!(candidate(&params, &both).is_ok());
        // input_qos is read-only once the node runs: the same value passes.
        let qos = |v: &str| changes(&[("input_qos".into(), ParameterValue::String(v.into()))]);
        let e = candidate(&params, &qos("sensor_data").unwrap()).unwrap_err();
        assert!(
            e.contains("read-only") && e.contains("-p input_qos:=sensor_data"),
            "{e}"
        );
        assert!(candidate(&params, &qos("reliable").unwrap()).is_ok());
        assert!(candidate(&params, &qos("bogus").unwrap())
            .unwrap_err()
            .contains("sensor_data"));
        assert!(view.describe(&["input_qos".into()])[0].read_only);
    }
}
