//! The node's command line and ROS 2 environment, parsed by the node itself
//! (ros2-client parses neither).
//!
//! ```text
//! bfp_force_node [--demo] [--params-file FILE] [--record FILE.mcap]
//!                [--ros-args [--params-file FILE] [-r __ns:=/ns] [-r __node:=name]
//!                            [-r [node:]from:=to]... [-p name:=value]...
//!                            [--log-level LEVEL] [--]]
//! ```
//!
//! The subset of the ROS 2 command-line rules that applies to a node:
//! several `--ros-args` sections may appear (each ends at `--` or at the end);
//! `-r`/`--remap` and `-p`/`--param` take their rule as the next argument;
//! a remap rule prefixed `node:` only applies when the node's name (before
//! remapping) is `node`; names in remap rules are resolved against the node's
//! namespace (`~` = the node's fully qualified name) and the first rule that
//! matches a name wins. Environment: `ROS_DOMAIN_ID`, `RMW_IMPLEMENTATION`
//! (which service mapping to speak), `ROS_AUTOMATIC_DISCOVERY_RANGE`
//! (`LOCALHOST` or `OFF`: RustDDS on 127.0.0.1 only) and the older
//! `ROS_LOCALHOST_ONLY=1`.

use std::fmt;
use std::path::PathBuf;

use ros2_client::{Name, NodeName};

/// Default node name.
pub const DEFAULT_NODE_NAME: &str = "bfp_force_node";

/// A command-line or environment error: printed with the usage hint, exit code 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

fn usage(msg: impl Into<String>) -> UsageError {
    UsageError(msg.into())
}

/// One `-r [node:]from:=to` rule (names as written).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for the node of this name, if given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// What the command line asks for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeArgs {
    /// Params files in the order given (later ones override earlier ones).
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value` in the order given: (name, value text).
    pub overrides: Vec<(String, String)>,
    /// Topic and service remapping rules, in the order given.
    pub remaps: Vec<Remap>,
    /// `__node:=` (last one wins), if any.
    pub node_name: Option<String>,
    /// `__ns:=` (last one wins), if any.
    pub namespace: Option<String>,
    /// `--record FILE`.
    pub record: Option<PathBuf>,
    /// `--log-level LEVEL` (an env-filter directive: `debug`, `info`, ...).
    pub log_level: Option<String>,
    /// `--demo`: run a simulated instrument beside the node.
    pub demo: bool,
    /// `-e`/`--enclave /NAME` (DDS-Security; default: the fully qualified name).
    pub enclave: Option<String>,
}

/// The outcome of parsing the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Run(NodeArgs),
    Help,
    Version,
}

/// The usage text of `--help`.
pub const USAGE: &str = "\
bfp_force_node: calibrated forces from pipette-aspiration force-probe signals (ROS 2 node)

Usage:
  bfp_force_node [--demo] [--params-file FILE] [--record FILE.mcap]
                 [--ros-args [--params-file FILE] [-r __ns:=/NS] [-r __node:=NAME]
                             [-r FROM:=TO]... [-p NAME:=VALUE]... [--log-level LEVEL] [--]]

Options:
  --demo               also run a simulated instrument (a piezo cycle and a
                       pressure, published over DDS on the node's input
                       topics) and print the live state once a second
  --params-file FILE   ROS 2 params file (node key `/**`, `/NS/NAME` or, in the
                       root namespace, `NAME`, then `ros__parameters`); several
                       files: later ones override earlier ones
  --record FILE.mcap   record every input and output to FILE (rosbag2 MCAP);
                       the same as -p record:=FILE
  -h, --help           this text
  -V, --version        the version

ROS arguments (after --ros-args):
  --params-file FILE   as above
  -r, --remap FROM:=TO remap a topic or service name (relative names resolve in
                       the node's namespace); __ns:=/NS and __node:=NAME set the
                       namespace and the node name; NODE:FROM:=TO only applies
                       to the node called NODE
  -p, --param N:=V     set parameter N (a YAML value), after the params files
  --log-level LEVEL    log level (error, warn, info, debug, trace); RUST_LOG wins
  -e, --enclave /NAME  the DDS-Security enclave (default: the node's fully
                       qualified name; ROS_SECURITY_ENCLAVE_OVERRIDE wins)

Topics (relative to the namespace): subscribes piezo/position (sensor_msgs/JointState)
and pipette/pressure (sensor_msgs/FluidPressure, suction = fluid_pressure -
pressure_offset); publishes force/estimate (bfp_interfaces/ForceEstimate),
force/wrench (geometry_msgs/WrenchStamped), stiffness (bfp_interfaces/Stiffness,
transient local) and /diagnostics; serves recompute_stiffness and tare
(std_srvs/Trigger: the latest piezo position becomes piezo_zero).

Environment: ROS_DOMAIN_ID (default 0), RMW_IMPLEMENTATION (service mapping;
default rmw_fastrtps_cpp), ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (DDS on
127.0.0.1 only), RUST_LOG (log filter). DDS-Security (a build with the
`security` feature): ROS_SECURITY_ENABLE=true, ROS_SECURITY_KEYSTORE,
ROS_SECURITY_ENCLAVE_OVERRIDE, ROS_SECURITY_STRATEGY (Enforce | Permissive).
";

/// Parses the arguments after the program name.
pub fn parse<I, S>(args: I) -> Result<Command, UsageError>
where
    I: IntoIterator<Item = S>,
    S: Into<std::ffi::OsString>,
{
    let args: Vec<String> = args
        .into_iter()
        .map(|a| {
            a.into()
                .into_string()
                .map_err(|a| usage(format!("argument {a:?} is not valid UTF-8")))
        })
        .collect::<Result<_, _>>()?;
    let mut out = NodeArgs::default();
    let mut i = 0;
    let mut in_ros_args = false;
    let value = |i: &mut usize, flag: &str| -> Result<String, UsageError> {
        *i += 1;
        args.get(*i)
            .cloned()
            .ok_or_else(|| usage(format!("{flag} needs a value")))
    };
    while i < args.len() {
        let arg = args[i].as_str();
        // `--flag=value` forms for the flags that take a value.
        let (flag, inline) = match arg.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f, Some(v.to_string())),
            _ => (arg, None),
        };
        let take = |i: &mut usize| -> Result<String, UsageError> {
            match &inline {
                Some(v) => Ok(v.clone()),
                None => value(i, flag),
            }
        };
        if in_ros_args {
            match flag {
                "--" => in_ros_args = false,
                "--ros-args" => {}
                "--params-file" => out.params_files.push(PathBuf::from(take(&mut i)?)),
                "-r" | "--remap" => {
                    let rule = take(&mut i)?;
                    add_remap(&mut out, &rule)?;
                }
                "-p" | "--param" => {
                    let rule = take(&mut i)?;
                    let (name, v) = rule.split_once(":=").ok_or_else(|| {
                        usage(format!("-p {rule:?}: a parameter rule is NAME:=VALUE"))
                    })?;
                    if name.is_empty() {
                        return Err(usage(format!("-p {rule:?}: the parameter name is empty")));
                    }
                    out.overrides.push((name.to_string(), v.to_string()));
                }
                "--log-level" => out.log_level = Some(take(&mut i)?),
                "-e" | "--enclave" => out.enclave = Some(take(&mut i)?),
                "--enable-rosout-logs"
                | "--disable-rosout-logs"
                | "--enable-stdout-logs"
                | "--disable-stdout-logs"
                | "--enable-external-lib-logs"
                | "--disable-external-lib-logs"
                | "--log-config-file"
                | "--log-file-name" => {
                    return Err(usage(format!(
                        "ROS argument {flag} is not supported by bfp_force_node \
                         (supported: --params-file, -r/--remap, -p/--param, --log-level, -e/--enclave)"
                    )))
                }
                other => {
                    return Err(usage(format!(
                        "unknown ROS argument {other:?} (supported: --params-file, \
                         -r/--remap, -p/--param, --log-level, -e/--enclave)"
                    )))
                }
            }
        } else {
            match flag {
                "--ros-args" => in_ros_args = true,
                "--params-file" => out.params_files.push(PathBuf::from(take(&mut i)?)),
                "--record" => out.record = Some(PathBuf::from(take(&mut i)?)),
                "--demo" => out.demo = true,
                "-h" | "--help" => return Ok(Command::Help),
                "-V" | "--version" => return Ok(Command::Version),
                // A stray `--` outside --ros-args ends nothing; ROS tools pass it.
                "--" => {}
                other => {
                    return Err(usage(format!(
                        "unknown argument {other:?} (ROS arguments go after --ros-args)"
                    )))
                }
            }
        }
        i += 1;
    }
    Ok(Command::Run(out))
}

fn add_remap(out: &mut NodeArgs, rule: &str) -> Result<(), UsageError> {
    let (lhs, to) = rule
        .split_once(":=")
        .ok_or_else(|| usage(format!("-r {rule:?}: a remap rule is FROM:=TO")))?;
    // `node:from` (a node-specific rule); a `~` or `/` cannot start a node name.
    let (node, from) = match lhs.split_once(':') {
        Some((n, f)) if !n.is_empty() => (Some(n.to_string()), f.to_string()),
        _ => (None, lhs.to_string()),
    };
    if from.is_empty() || to.is_empty() {
        return Err(usage(format!(
            "-r {rule:?}: both sides of a remap rule must be names"
        )));
    }
    out.remaps.push(Remap {
        node,
        from,
        to: to.to_string(),
    });
    Ok(())
}

/// The log filter of the node when `RUST_LOG` is not set: this crate (the
/// library and the binary) at `level` (`info` unless `--log-level` says
/// otherwise), every other crate at `warn`, and the DDS stack only at
/// `error`, so that a healthy node prints only its own lines:
///
/// - RustDDS 0.15.1 warns at every send from a writer to a reader of its
///   own participant when the participant has only loopback locators
///   (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` on a host whose `lo` has no
///   multicast, the Linux default): it sends to loopback locators only after
///   it has seen a peer's traffic come from a loopback address, and it never
///   records its own traffic (`MessageReceiver::record_observation`), so its
///   own built-in readers stay unreachable ("send_message_to_readers: No
///   locators for RtpsReaderProxy", about 40 lines a second). Nothing this
///   node does needs that self-traffic: the node reads no topic it writes.
/// - its multicast listener logs an error at shutdown when it leaves a
///   group it never joined (`lo` without multicast): the `udp_listener`
///   module has no other error line, it is off;
/// - ros2-client warns when `ROS_DISTRO` is unset; [`ros_env`] does its own
///   check (an unset `ROS_DISTRO` is fine for a binary built for one
///   distribution, another distribution is a warning).
pub fn log_filter(level: &str) -> String {
    format!(
        "warn,bfp_force={level},bfp_force_node={level},rustdds=error,\
         rustdds::network::udp_listener=off,ros2_client=error,ros2_client::distributions=off"
    )
}

/// How RustDDS finds its peers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every interface (ROS 2's SUBNET, the default).
    Subnet,
    /// 127.0.0.1 only (`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` or `OFF`,
    /// or `ROS_LOCALHOST_ONLY=1`).
    Localhost,
}

/// The service mapping to speak (ros2-client's `ServiceMapping`, named here
/// so that this module stays free of DDS types).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mapping {
    Enhanced,
    Basic,
    Cyclone,
}

/// The ROS 2 environment of the node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosEnv {
    pub domain_id: u16,
    pub rmw: String,
    pub mapping: Mapping,
    pub discovery: DiscoveryRange,
    /// The `ROS_SECURITY_*` variables (see [`super::security`]).
    pub security: super::security::SecurityEnv,
    /// Things worth a warning (unknown RMW, ignored variables).
    pub warnings: Vec<String>,
}

/// Reads the ROS 2 environment through `get` (`std::env::var` in the node).
///
/// `RMW_IMPLEMENTATION`: unset, `rmw_fastrtps_cpp` or
/// `rmw_fastrtps_dynamic_cpp` -> Enhanced (the mapping Fast DDS speaks);
/// `rmw_connextdds` -> Enhanced, or Basic when
/// `RMW_CONNEXT_REQUEST_REPLY_MAPPING=basic`; `rmw_cyclonedds_cpp` ->
/// ros2-client's Cyclone mapping (not tested here); `rmw_zenoh_cpp` -> an
/// error (this node speaks DDS only, it could never meet a Zenoh peer);
/// anything else -> Enhanced with a warning.
pub fn ros_env(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, UsageError> {
    let mut warnings = Vec::new();
    let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
        None => 0,
        Some(s) if s.is_empty() => 0,
        Some(s) => match s.parse::<u16>() {
            Ok(d) if d <= 232 => d,
            _ => {
                return Err(usage(format!(
                    "ROS_DOMAIN_ID={s:?}: must be an integer from 0 to 232"
                )))
            }
        },
    };
    let rmw = get("RMW_IMPLEMENTATION")
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "rmw_fastrtps_cpp".to_string());
    let mapping = match rmw.as_str() {
        "rmw_fastrtps_cpp" | "rmw_fastrtps_dynamic_cpp" => Mapping::Enhanced,
        "rmw_connextdds" | "rmw_connextdds_cpp" => {
            match get("RMW_CONNEXT_REQUEST_REPLY_MAPPING").as_deref() {
                Some("basic") => Mapping::Basic,
                _ => Mapping::Enhanced,
            }
        }
        "rmw_cyclonedds_cpp" => {
            warnings.push(
                "RMW_IMPLEMENTATION=rmw_cyclonedds_cpp: services use ros2-client's Cyclone \
                 mapping, which is not tested with this node; topics work as with any DDS"
                    .to_string(),
            );
            Mapping::Cyclone
        }
        "rmw_zenoh_cpp" => {
            return Err(usage(
                "RMW_IMPLEMENTATION=rmw_zenoh_cpp: bfp_force_node speaks DDS only \
                 (ros2-client's DDS backend) and cannot meet Zenoh peers; run it with \
                 a DDS RMW (rmw_fastrtps_cpp, the default)",
            ))
        }
        other => {
            warnings.push(format!(
                "RMW_IMPLEMENTATION={other:?} is not known to bfp_force_node: using the \
                 Enhanced service mapping (the one rmw_fastrtps_cpp speaks)"
            ));
            Mapping::Enhanced
        }
    };
    let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .map(|s| s.trim().to_ascii_uppercase())
        .filter(|s| !s.is_empty());
    let discovery = match range.as_deref() {
        Some("LOCALHOST") => DiscoveryRange::Localhost,
        Some("OFF") => {
            warnings.push(
                "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS cannot switch discovery off; \
                 keeping it on 127.0.0.1 only"
                    .to_string(),
            );
            DiscoveryRange::Localhost
        }
        Some("SUBNET") | Some("SYSTEM_DEFAULT") => DiscoveryRange::Subnet,
        Some(other) => {
            warnings.push(format!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE={other:?} is not one of SUBNET, LOCALHOST, \
                 OFF, SYSTEM_DEFAULT: using SUBNET"
            ));
            DiscoveryRange::Subnet
        }
        None => match get("ROS_LOCALHOST_ONLY").as_deref().map(str::trim) {
            Some("1") => DiscoveryRange::Localhost,
            _ => DiscoveryRange::Subnet,
        },
    };
    if get("ROS_STATIC_PEERS").is_some_and(|s| !s.trim().is_empty()) {
        warnings.push("ROS_STATIC_PEERS is not supported by bfp_force_node: ignored".into());
    }
    // The binary is built for one distribution: an unset ROS_DISTRO (a shell
    // without a ROS setup sourced) is no problem, another one may be.
    let built = ros2_client::COMPILED_ROS_DISTRO.as_str();
    match get("ROS_DISTRO").map(|s| s.trim().to_string()) {
        None => {}
        Some(d) if d.is_empty() || d == built => {}
        Some(d) => warnings.push(format!(
            "ROS_DISTRO={d:?}: bfp_force_node speaks ROS 2 {built} (ros2-client's `{built}` \
             feature); peers of another distribution may not interoperate"
        )),
    }
    let security = super::security::SecurityEnv::read(&get, &mut warnings);
    Ok(RosEnv {
        domain_id,
        rmw,
        mapping,
        discovery,
        security,
        warnings,
    })
}

/// The node's name, namespace and remapping, with names resolved as rcl does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Names {
    /// Base name (`bfp_force_node`).
    pub node: String,
    /// Namespace, `/` or `/a/b`.
    pub namespace: String,
    remaps: Vec<Remap>,
}

impl Names {
    /// From the parsed arguments: `__node`/`__ns` applied, names checked.
    pub fn new(args: &NodeArgs) -> Result<Names, UsageError> {
        let mut node = DEFAULT_NODE_NAME.to_string();
        let mut namespace = "/".to_string();
        let original = DEFAULT_NODE_NAME;
        let mut remaps = Vec::new();
        for r in &args.remaps {
            if r.node.as_deref().is_some_and(|n| n != original) {
                continue;
            }
            match r.from.as_str() {
                "__node" | "__name" => node = r.to.clone(),
                "__ns" => namespace = r.to.clone(),
                _ => remaps.push(r.clone()),
            }
        }
        if let Some(n) = &args.node_name {
            node.clone_from(n);
        }
        if let Some(ns) = &args.namespace {
            namespace.clone_from(ns);
        }
        if !namespace.starts_with('/') {
            namespace.insert(0, '/');
        }
        if namespace.len() > 1 && namespace.ends_with('/') {
            namespace.pop();
        }
        NodeName::new(&namespace, &node).map_err(|e| {
            usage(format!(
                "node name {node:?} in namespace {namespace:?} is not a valid ROS name: {e}"
            ))
        })?;
        let names = Names {
            node,
            namespace,
            remaps,
        };
        // Every rule's names must be valid names once expanded.
        for r in &names.remaps {
            for n in [&r.from, &r.to] {
                names
                    .expand(n)
                    .map_err(|e| usage(format!("remap rule {}:={}: {e}", r.from, r.to)))?;
            }
        }
        Ok(names)
    }

    /// The node's fully qualified name (`/ns/name`).
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        }
    }

    /// A topic or service name made absolute: `/x` stays, `~/x` is under the
    /// node's fully qualified name, anything else under the namespace.
    pub fn expand(&self, name: &str) -> Result<String, String> {
        let full = if name.starts_with('/') {
            name.to_string()
        } else if name == "~" {
            self.fully_qualified()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified())
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        };
        Name::parse(&full).map_err(|e| format!("{name:?} is not a valid ROS name: {e}"))?;
        Ok(full)
    }

    /// The absolute name a topic or service `name` ends up with after the
    /// remapping rules (the first rule whose expanded FROM equals the
    /// expanded name wins).
    pub fn resolve(&self, name: &str) -> Result<String, String> {
        let full = self.expand(name)?;
        for r in &self.remaps {
            if self.expand(&r.from)? == full {
                return self.expand(&r.to);
            }
        }
        Ok(full)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(args: &[&str]) -> NodeArgs {
        match parse(args.iter().copied()).unwrap() {
            Command::Run(a) => a,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn plain_and_ros_args() {
        let a = run(&[
            "--params-file",
            "a.yaml",
            "--record=x.mcap",
            "--ros-args",
            "--params-file",
            "b.yaml",
            "-r",
            "__ns:=/rig1",
            "-r",
            "__node:=probe",
            "--remap",
            "piezo/position:=/stage/z",
            "-p",
            "tier:=exact",
            "--param",
            "pressure:=300",
            "--log-level",
            "debug",
        ]);
        assert_eq!(
            a.params_files,
            vec![PathBuf::from("a.yaml"), PathBuf::from("b.yaml")]
        );
        assert_eq!(a.record, Some(PathBuf::from("x.mcap")));
        assert_eq!(
            a.overrides,
            vec![
                ("tier".to_string(), "exact".to_string()),
                ("pressure".to_string(), "300".to_string())
            ]
        );
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        let n = Names::new(&a).unwrap();
        assert_eq!((n.node.as_str(), n.namespace.as_str()), ("probe", "/rig1"));
        assert_eq!(n.fully_qualified(), "/rig1/probe");
        assert_eq!(n.resolve("piezo/position").unwrap(), "/stage/z");
        assert_eq!(
            n.resolve("pipette/pressure").unwrap(),
            "/rig1/pipette/pressure"
        );
        assert_eq!(n.resolve("/diagnostics").unwrap(), "/diagnostics");
        assert_eq!(n.resolve("~/x").unwrap(), "/rig1/probe/x");
    }

    #[test]
    fn ros_args_sections_end_at_double_dash() {
        let a = run(&[
            "--ros-args",
            "-p",
            "tier:=linear",
            "--",
            "--record",
            "r.mcap",
        ]);
        assert_eq!(a.record, Some(PathBuf::from("r.mcap")));
        assert_eq!(a.overrides.len(), 1);
        assert!(!a.demo);
        assert!(run(&["--demo", "--params-file", "x.yaml"]).demo);
    }

    #[test]
    fn errors_name_the_argument() {
        for bad in [
            vec!["--bogus"],
            vec!["positional"],
            vec!["--ros-args", "--bogus"],
            vec!["--ros-args", "-p", "novalue"],
            vec!["--ros-args", "-r", "from_only"],
            vec!["--params-file"],
            vec!["--ros-args", "--enclave"],
        ] {
            let e = parse(bad.iter().copied()).unwrap_err();
            assert!(!e.0.is_empty(), "{bad:?}");
        }
        assert!(parse(["--bogus"]).unwrap_err().0.contains("--bogus"));
        assert_eq!(parse(["-h"]).unwrap(), Command::Help);
        assert_eq!(parse(["--version"]).unwrap(), Command::Version);
    }

    #[test]
    fn node_specific_rules_and_bad_names() {
        let a = run(&[
            "--ros-args",
            "-r",
            "other:__ns:=/nope",
            "-r",
            "bfp_force_node:__ns:=/yes",
            "-r",
            "other:force/estimate:=/x",
        ]);
        let n = Names::new(&a).unwrap();
        assert_eq!(n.namespace, "/yes");
        assert_eq!(n.resolve("force/estimate").unwrap(), "/yes/force/estimate");
        let a = run(&["--ros-args", "-r", "__node:=1bad"]);
        assert!(Names::new(&a).is_err());
        let a = run(&["--ros-args", "-r", "x:=/a//b"]);
        assert!(Names::new(&a).is_err());
        // First matching rule wins; rules see the namespace.
        let a = run(&[
            "--ros-args",
            "-r",
            "__ns:=/r",
            "-r",
            "/r/stiffness:=cal",
            "-r",
            "stiffness:=other",
        ]);
        assert_eq!(
            Names::new(&a).unwrap().resolve("stiffness").unwrap(),
            "/r/cal"
        );
    }

    #[test]
    fn environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let e = ros_env(env(&[])).unwrap();
        assert_eq!(
            (e.domain_id, e.mapping, e.discovery),
            (0, Mapping::Enhanced, DiscoveryRange::Subnet)
        );
        let e = ros_env(env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
            ("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
        ]))
        .unwrap();
        assert_eq!(
            (e.domain_id, e.mapping, e.discovery),
            (42, Mapping::Enhanced, DiscoveryRange::Localhost)
        );
        assert!(e.warnings.is_empty());
        assert!(ros_env(env(&[("ROS_DOMAIN_ID", "x")])).is_err());
        assert!(ros_env(env(&[("ROS_DOMAIN_ID", "233")])).is_err());
        assert!(ros_env(env(&[("RMW_IMPLEMENTATION", "rmw_zenoh_cpp")])).is_err());
        let e = ros_env(env(&[("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")])).unwrap();
        assert_eq!(e.mapping, Mapping::Cyclone);
        assert!(!e.warnings.is_empty());
        let e = ros_env(env(&[("ROS_LOCALHOST_ONLY", "1")])).unwrap();
        assert_eq!(e.discovery, DiscoveryRange::Localhost);
        // ROS_DISTRO: unset or the built one is quiet, another one is a warning.
        assert!(ros_env(env(&[("ROS_DISTRO", "kilted")]))
            .unwrap()
            .warnings
            .is_empty());
        let e = ros_env(env(&[("ROS_DISTRO", "humble")])).unwrap();
        assert!(e.warnings[0].contains("humble"), "{:?}", e.warnings);
    }

    #[test]
    fn default_log_filter_quiets_third_parties() {
        let f = log_filter("info");
        assert!(f.starts_with("warn,bfp_force=info,bfp_force_node=info,"));
        assert!(f.contains("rustdds=error"));
        assert!(f.contains("ros2_client=error"));
        assert!(f.contains("ros2_client::distributions=off"));
        tracing_subscriber::EnvFilter::try_new(&f).unwrap();
        tracing_subscriber::EnvFilter::try_new(log_filter("debug")).unwrap();
    }
}
