//! `bfp param get|set` (feature `ros`): a running node's parameters over
//! DDS ([`crate::tools::param`]), secured as `bfp load` is.
//!
//! Exit status: 0 when every name is set (get) or every value is taken
//! (set); 1 when the node answered no (a name it does not have, a value it
//! refuses: its reason on stderr); 2 for every other error (no service
//! within `--timeout`, an enclave denied the call, bad arguments).

use std::time::Duration;

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use ros2_client::ParameterValue;
use serde_json::{json, Value as Json};

use crate::cli::Refused;
use crate::ros::params;
use crate::tools::param::{self, ParamOptions};

/// Arguments of `bfp param`.
#[derive(Args)]
pub struct ParamArgs {
    #[command(subcommand)]
    pub action: ParamAction,
}

#[derive(Subcommand)]
pub enum ParamAction {
    /// Print parameters of a running node, one `NAME: VALUE` line each (YAML)
    Get(GetArgs),
    /// Set parameters of a running node (one SetParameters request)
    Set(SetArgs),
}

/// What `get` and `set` share.
#[derive(Args)]
pub struct Target {
    /// The node's fully qualified name
    #[arg(long, default_value = "/bfp_force_node", value_name = "/NS/NAME")]
    pub node: String,
    /// How long to wait for the node's service and its reply (s)
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    pub timeout: f64,
    /// Print one JSON object (get: `node`, `values`; set: `node`, `results`)
    #[arg(long)]
    pub json: bool,
    /// DDS-Security enclave (with ROS_SECURITY_ENABLE=true; default /bfp_param; ROS_SECURITY_ENCLAVE_OVERRIDE wins)
    #[arg(long, value_name = "/NAME")]
    pub enclave: Option<String>,
}

#[derive(Args)]
pub struct GetArgs {
    /// Parameter names
    #[arg(required = true, value_name = "NAME")]
    pub names: Vec<String>,
    #[command(flatten)]
    pub target: Target,
}

#[derive(Args)]
pub struct SetArgs {
    /// NAME=VALUE, the value read as `ros2 param set` reads it (YAML), typed as the node declares NAME (a double takes `5` as 5.0)
    #[arg(required = true, value_name = "NAME=VALUE")]
    pub assignments: Vec<String>,
    #[command(flatten)]
    pub target: Target,
}

impl ParamArgs {
    /// Whether the output asked for is JSON.
    pub fn json(&self) -> bool {
        match &self.action {
            ParamAction::Get(a) => a.target.json,
            ParamAction::Set(a) => a.target.json,
        }
    }
}

fn options(t: &Target) -> Result<ParamOptions> {
    if !(t.timeout > 0.0 && t.timeout.is_finite()) {
        bail!("--timeout {}: must be > 0", t.timeout);
    }
    Ok(ParamOptions {
        node: t.node.clone(),
        timeout: Duration::from_secs_f64(t.timeout),
        enclave: t.enclave.clone(),
    })
}

fn env() -> Result<crate::ros::args::RosEnv> {
    crate::ros::args::ros_env(|k| std::env::var(k).ok()).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Runs `bfp param get` or `bfp param set`.
pub fn run(a: ParamArgs) -> Result<()> {
    match a.action {
        ParamAction::Get(a) => get(a),
        ParamAction::Set(a) => set(a),
    }
}

fn get(a: GetArgs) -> Result<()> {
    let o = options(&a.target)?;
    let values = param::get(&o, &env()?, &a.names).map_err(|e| anyhow::anyhow!(e))?;
    let node = o.node_name();
    let missing: Vec<&str> = a
        .names
        .iter()
        .zip(&values)
        .filter(|(_, v)| **v == ParameterValue::NotSet)
        .map(|(n, _)| n.as_str())
        .collect();
    if a.target.json {
        let map: serde_json::Map<String, Json> = a
            .names
            .iter()
            .zip(&values)
            .map(|(n, v)| (n.clone(), to_json(v)))
            .collect();
        println!("{}", json!({ "node": node, "values": map }));
    } else {
        for (n, v) in a.names.iter().zip(&values) {
            if *v != ParameterValue::NotSet {
                println!("{n}: {}", yaml_text(v));
            }
        }
    }
    if !missing.is_empty() {
        return Err(Refused(format!("{node} has no parameter {}", missing.join(", "))).into());
    }
    Ok(())
}

fn set(a: SetArgs) -> Result<()> {
    let o = options(&a.target)?;
    let mut values = Vec::new();
    for s in &a.assignments {
        let Some((name, text)) = s.split_once('=') else {
            bail!("{s:?}: a value is NAME=VALUE");
        };
        if name.is_empty() {
            bail!("{s:?}: no parameter name before =");
        }
        values.push((name.to_string(), params::value_for(name, text)));
    }
    let results = param::set(&o, &env()?, &values).map_err(|e| anyhow::anyhow!(e))?;
    let node = o.node_name();
    if a.target.json {
        let results: Vec<Json> = values
            .iter()
            .zip(&results)
            .map(|((n, v), r)| {
                json!({
                    "name": n,
                    "value": to_json(v),
                    "successful": r.is_ok(),
                    "reason": r.as_ref().err().cloned().unwrap_or_default(),
                })
            })
            .collect();
        println!("{}", json!({ "node": node, "results": results }));
    } else {
        for ((n, v), r) in values.iter().zip(&results) {
            if r.is_ok() {
                println!("{n}: {}", yaml_text(v));
            }
        }
    }
    let refused: Vec<String> = values
        .iter()
        .zip(&results)
        .filter_map(|((n, _), r)| r.as_ref().err().map(|why| format!("{n}: {why}")))
        .collect();
    if !refused.is_empty() {
        return Err(Refused(format!("{node} refused {}", refused.join("; "))).into());
    }
    Ok(())
}

/// A double as YAML reads it back as a double (`5.0`, `1.25e-6`, `.nan`).
fn double_text(x: f64) -> String {
    if x.is_nan() {
        ".nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { ".inf" } else { "-.inf" }.into()
    } else {
        format!("{x:?}")
    }
}

/// A parameter value as a YAML scalar or flow list (a params file's
/// `ros__parameters` take the lines of `bfp param get`).
fn yaml_text(v: &ParameterValue) -> String {
    fn string(s: &str) -> String {
        serde_yaml_ng::to_string(s)
            .map(|t| t.trim_end().to_string())
            .unwrap_or_else(|_| format!("{s:?}"))
    }
    fn list<T>(items: &[T], f: impl Fn(&T) -> String) -> String {
        let parts: Vec<String> = items.iter().map(f).collect();
        format!("[{}]", parts.join(", "))
    }
    match v {
        ParameterValue::NotSet => "~".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(x) => double_text(*x),
        ParameterValue::String(s) => string(s),
        ParameterValue::ByteArray(a) => list(a, |b| b.to_string()),
        ParameterValue::BooleanArray(a) => list(a, |b| b.to_string()),
        ParameterValue::IntegerArray(a) => list(a, |i| i.to_string()),
        ParameterValue::DoubleArray(a) => list(a, |x| double_text(*x)),
        ParameterValue::StringArray(a) => list(a, |s| string(s)),
    }
}

/// A parameter value in JSON (not set: null; a NaN or infinite double: null).
fn to_json(v: &ParameterValue) -> Json {
    match v {
        ParameterValue::NotSet => Json::Null,
        ParameterValue::Boolean(b) => json!(b),
        ParameterValue::Integer(i) => json!(i),
        ParameterValue::Double(x) => json!(x),
        ParameterValue::String(s) => json!(s),
        ParameterValue::ByteArray(a) => json!(a),
        ParameterValue::BooleanArray(a) => json!(a),
        ParameterValue::IntegerArray(a) => json!(a),
        ParameterValue::DoubleArray(a) => json!(a),
        ParameterValue::StringArray(a) => json!(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_print_as_yaml_reads_them_back() {
        assert_eq!(yaml_text(&ParameterValue::Double(5.0)), "5.0");
        assert_eq!(yaml_text(&ParameterValue::Double(1.25e-6)), "1.25e-6");
        assert_eq!(yaml_text(&ParameterValue::Double(245.16625)), "245.16625");
        assert_eq!(yaml_text(&ParameterValue::String("auto".into())), "auto");
        assert_eq!(yaml_text(&ParameterValue::String("123".into())), "'123'");
        assert_eq!(yaml_text(&ParameterValue::String(String::new())), "''");
        assert_eq!(
            yaml_text(&ParameterValue::DoubleArray(vec![1.0, f64::INFINITY])),
            "[1.0, .inf]"
        );
        for v in [
            ParameterValue::Double(5.0),
            ParameterValue::Double(1.25e-6),
            ParameterValue::Boolean(true),
            ParameterValue::Integer(-3),
        ] {
            let back: serde_yaml_ng::Value = serde_yaml_ng::from_str(&yaml_text(&v)).unwrap();
            match (&v, back) {
                (ParameterValue::Double(x), serde_yaml_ng::Value::Number(n)) => {
                    assert!(n.is_f64() && n.as_f64() == Some(*x), "{v:?}")
                }
                (ParameterValue::Boolean(b), serde_yaml_ng::Value::Bool(c)) => assert_eq!(*b, c),
                (ParameterValue::Integer(i), serde_yaml_ng::Value::Number(n)) => {
                    assert_eq!(n.as_i64(), Some(*i))
                }
                (v, back) => panic!("{v:?} read back as {back:?}"),
            }
        }
    }
}
