//! `bfp param`: a parameter client of a running node over DDS, on its
//! `get_parameters` and `set_parameters` services (the types the node's
//! servers use: ros2-client's `rcl_interfaces`, [`params::ParamService`]).
//! It opens its context as `bfp load` does
//! ([`security::client_context`]), so a secured lab can set parameters
//! with an enclave of its own (rclpy from pip has no DDS-Security).
//!
//! A call: the client sends an empty request of the same service (no names,
//! no parameters: the node answers it and changes nothing) every 250 ms
//! until one is answered, so that both of its endpoints and the node's are
//! matched; then the request itself, once; all within the timeout.

use std::time::{Duration, Instant};

use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{Name, NodeName, NodeOptions, ParameterValue, ServiceTypeName};

use crate::ros::args::RosEnv;
use crate::ros::node::{service_mapping, service_qos};
use crate::ros::params::{self, ParamService};
use crate::ros::security::{self, Security};

/// The client's node name (in the root namespace); its default enclave is
/// `/bfp_param`.
pub const PARAM_NODE_NAME: &str = "bfp_param";

/// How often the empty request is sent until the node answers.
const PROBE_PERIOD: Duration = Duration::from_millis(250);

/// How often the client looks for a reply.
const POLL: Duration = Duration::from_millis(5);

/// Where and how `bfp param` asks.
#[derive(Clone, Debug)]
pub struct ParamOptions {
    /// The node's fully qualified name (`/bfp_force_node`; a name without
    /// a leading `/` is in the root namespace).
    pub node: String,
    /// For the whole call: discovery, matching and the reply.
    pub timeout: Duration,
    /// The DDS-Security enclave (`--enclave`; default `/bfp_param`, and
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` wins).
    pub enclave: Option<String>,
}

impl ParamOptions {
    /// The node's fully qualified name, with its leading `/`.
    pub fn node_name(&self) -> String {
        let n = self.node.trim_end_matches('/');
        if n.starts_with('/') {
            n.to_string()
        } else {
            format!("/{n}")
        }
    }
}

/// The values of `names` on the node, in order (`NotSet` for a name the
/// node does not have).
pub fn get(
    options: &ParamOptions,
    env: &RosEnv,
    names: &[String],
) -> Result<Vec<ParameterValue>, String> {
    let probe = rcl::GetParametersRequest { names: Vec::new() };
    let request = rcl::GetParametersRequest {
        names: names.to_vec(),
    };
    let resp: rcl::GetParametersResponse =
        call(options, env, params::GET_PARAMETERS, probe, request)?;
    if resp.values.len() != names.len() {
        return Err(format!(
            "{}: {} values for {} names",
            params::GET_PARAMETERS.of(&options.node_name()),
            resp.values.len(),
            names.len()
        ));
    }
    Ok(resp.values.into_iter().map(ParameterValue::from).collect())
}

/// Sets `values` on the node in one `SetParameters` request; the node's
/// answer for each, in order (Err: its reason for refusing that one).
pub fn set(
    options: &ParamOptions,
    env: &RosEnv,
    values: &[(String, ParameterValue)],
) -> Result<Vec<Result<(), String>>, String> {
    let probe = rcl::SetParametersRequest {
        parameter: Vec::new(),
    };
    let request = rcl::SetParametersRequest {
        parameter: values
            .iter()
            .map(|(name, value)| raw::Parameter {
                name: name.clone(),
                value: value.clone().into(),
            })
            .collect(),
    };
    let resp: rcl::SetParametersResponse =
        call(options, env, params::SET_PARAMETERS, probe, request)?;
    if resp.results.len() != values.len() {
        return Err(format!(
            "{}: {} results for {} parameters",
            params::SET_PARAMETERS.of(&options.node_name()),
            resp.results.len(),
            values.len()
        ));
    }
    Ok(resp
        .results
        .into_iter()
        .map(|r| if r.successful { Ok(()) } else { Err(r.reason) })
        .collect())
}

/// One call of `service` on the node: `probe` until answered, then
/// `request`; its reply, or a one-line error naming the service.
fn call<Req, Resp>(
    options: &ParamOptions,
    env: &RosEnv,
    service: ParamService,
    probe: Req,
    request: Req,
) -> Result<Resp, String>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    if options.timeout.is_zero() {
        return Err("--timeout must be > 0".into());
    }
    let start = Instant::now();
    let deadline = start + options.timeout;
    let full = service.of(&options.node_name());
    let name = Name::parse(&full).map_err(|e| format!("service {full:?}: {e}"))?;
    let (context, secured) = security::client_context(
        env,
        options.enclave.as_deref(),
        &format!("/{PARAM_NODE_NAME}"),
        "bfp param",
    )?;
    let node_name = NodeName::new("/", PARAM_NODE_NAME).map_err(|e| e.to_string())?;
    // No ros2-client Spinner (see crate::ros::node::run).
    let mut node = context
        .new_node(
            node_name,
            NodeOptions::new().start_parameter_services(false),
        )
        .map_err(|e| format!("DDS node: {e:?}"))?;
    let q = service_qos();
    let client = node
        .create_client::<Req, Resp>(
            service_mapping(env.mapping),
            &name,
            &ServiceTypeName::new(params::RCL_INTERFACES, service.type_name),
            q.clone(),
            q,
        )
        .map_err(|e| refused_client(&e, &full, &secured))?;

    let waited = || format!("{} s", options.timeout.as_secs_f64());
    let send = |r: Req| {
        client
            .send_request(r)
            .map_err(|e| format!("{full}: sending the request: {e:?}"))
    };
    // Until the node answers an empty request.
    let mut probes = Vec::new();
    let mut next_probe = Instant::now();
    'probing: loop {
        let now = Instant::now();
        if now >= deadline {
            let found = context
                .domain_participant()
                .discovered_readers()
                .iter()
                .any(|r| r.subscription_topic_data.topic_name == format!("rq{full}Request"));
            return Err(if found {
                format!(
                    "{full}: no reply within {} (the service was discovered, but did not answer)",
                    waited()
                )
            } else {
                format!(
                    "no service {full} within {} (ROS_DOMAIN_ID {}{}): is the node running, \
                     and is --node its fully qualified name?",
                    waited(),
                    env.domain_id,
                    match &secured {
                        Security::Off => String::new(),
                        Security::Enclave { name, .. } => format!(", enclave {name}"),
                    }
                )
            });
        }
        if now >= next_probe {
            probes.push(send(probe.clone())?);
            next_probe = now + PROBE_PERIOD;
        }
        while let Ok(Some((id, _))) = client.receive_response() {
            if probes.contains(&id) {
                break 'probing;
            }
        }
        std::thread::sleep(POLL);
    }
    // The request itself, once: both ways are matched now, and reliable.
    let id = send(request)?;
    loop {
        while let Ok(Some((got, resp))) = client.receive_response() {
            if got == id {
                return Ok(resp);
            }
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "{full}: no reply within {} (the node answered an empty request, then not this one)",
                waited()
            ));
        }
        std::thread::sleep(POLL);
    }
}

/// The error of a client that could not be made: in words when the
/// enclave's own permissions refuse it (RustDDS's access control, at the
/// creation of the request writer or the reply reader).
fn refused_client(e: &ros2_client::CreateError, full: &str, secured: &Security) -> String {
    let text = e.to_string();
    match (secured, text.contains("not allowed by security")) {
        (Security::Enclave { name, .. }, true) => format!(
            "DDS-Security: enclave {name} may not call {full} \
             (its permissions do not allow requests on rq{full}Request; RustDDS: {text})"
        ),
        _ => format!("{full}: cannot make the client: {text}"),
    }
}
