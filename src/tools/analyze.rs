//! Offline re-analysis of a recording: the recorded piezo and pressure
//! streams run through the node's own [`Pipeline`] again, with any tier,
//! and the result is compared with what the node published live. The
//! parameter changes the node recorded (`/parameter_events` of the node
//! named in the scene metadata: a `tare`, a `piezo_sign`, a geometry) take
//! effect where they did live, except `tier`, which is the analysis's own
//! choice.

use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::record::{
    Bag, BagMessage, OfferedQos, RecordError, Recorder, RecorderOptions, SCENE_FQN_KEY,
    SCENE_METADATA, SCENE_PARAMS_KEY,
};
use crate::ros::msgs::{
    from_cdr, schema_text, type_hash, ContactEvent, FluidPressure, ForceEstimate, JointState,
    ParameterEvent, RosMessage, Stiffness, WrenchStamped,
};
use crate::ros::pipeline::{Outputs, Pipeline, PressureUpdate};
use crate::scene::{Params, Reader};

/// Why an analysis could not run.
#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    #[error(transparent)]
    Bag(#[from] RecordError),
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Params(#[from] crate::scene::ParamError),
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
}

/// Which topics carry the inputs (suffix match, so a namespace is fine).
#[derive(Clone, Debug)]
pub struct Topics {
    pub piezo: String,
    pub pressure: String,
    pub estimate: String,
    /// The node's `contact_events`.
    pub events: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            piezo: "piezo/position".into(),
            pressure: "pipette/pressure".into(),
            estimate: "force/estimate".into(),
            events: "contact_events".into(),
        }
    }
}

/// One re-analysed sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    pub log_time: u64,
    pub stamp: f64,
    pub estimate: ForceEstimate,
    /// What the node published live for the same input, if recorded.
    pub live_force: Option<f64>,
    /// The contact cycle this sample ended (the pipeline's detector).
    pub event: Option<ContactEvent>,
}

/// What an analysis found.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    pub samples: u64,
    pub valid: u64,
    pub past_force_maximum: u64,
    pub pressure_messages: u64,
    /// Recorded parameter changes applied on the way.
    pub parameter_changes: u64,
    pub compared: u64,
    /// Over samples valid both live and now (N).
    pub max_force_difference: f64,
    pub rms_force_difference: f64,
    /// The largest calibration uncertainty of a valid sample (N, 1 sigma;
    /// null without `*_sigma` keys): systematic, the same error for every
    /// sample of the session, so it bounds no average away.
    pub max_force_uncertainty: f64,
    pub seconds: f64,
    pub seconds_per_million_samples: f64,
    /// The contact events of the re-analysed stream, summed up.
    pub events: crate::events::Summary,
}

fn topic_matches(topic: &str, suffix: &str) -> bool {
    topic == suffix || topic.ends_with(&format!("/{}", suffix.trim_start_matches('/')))
}

/// The params an analysis uses: `params` if given, else the scene the node
/// stored in the bag.
pub fn scene_params(bag: &Bag, params: Option<&Path>) -> Result<Params, AnalyzeError> {
    match params {
        Some(p) => Ok(Params::load(p, Reader::Cli)?),
        None => {
            let yaml = bag.scene_yaml().ok_or_else(|| {
                AnalyzeError::Input(format!(
                    "the bag has no scene (metadata {SCENE_METADATA}/{SCENE_PARAMS_KEY}): give --params FILE"
                ))
            })?;
            Ok(Params::from_yaml(yaml, Reader::Cli)?)
        }
    }
}

/// Re-runs the recorded inputs through the pipeline; `progress` hears of
/// each sample (done, total).
pub fn analyze(
    bag: &Bag,
    params: &Params,
    topics: &Topics,
    mut progress: impl FnMut(u64, u64),
) -> Result<(Vec<Sample>, Summary), AnalyzeError> {
    let check_type = |m: &BagMessage, want: &str| -> Result<(), AnalyzeError> {
        if m.type_name != want {
            return Err(AnalyzeError::Input(format!(
                "topic {} has type {:?}, expected {want}",
                m.topic, m.type_name
            )));
        }
        Ok(())
    };
    let mut inputs: Vec<&BagMessage> = Vec::new();
    let mut live: HashMap<(i32, u32), Vec<f64>> = HashMap::new();
    let mut piezo_count = 0u64;
    for m in &bag.messages {
        if topic_matches(&m.topic, &topics.piezo) {
            check_type(m, JointState::TYPE_NAME)?;
            piezo_count += 1;
            inputs.push(m);
        } else if topic_matches(&m.topic, &topics.pressure) {
            check_type(m, FluidPressure::TYPE_NAME)?;
            inputs.push(m);
        } else if m.type_name == ParameterEvent::TYPE_NAME
            && topic_matches(&m.topic, "/parameter_events")
            && bag.scene_node().is_some()
        {
            inputs.push(m);
        } else if topic_matches(&m.topic, &topics.estimate) {
            check_type(m, ForceEstimate::TYPE_NAME)?;
            let e: ForceEstimate = decode(m)?;
            if e.valid {
                live.entry((e.header.stamp.sec, e.header.stamp.nanosec))
                    .or_default()
                    .push(e.force);
            }
        }
    }
    if piezo_count == 0 {
        let seen: Vec<&str> = {
            let mut t: Vec<&str> = bag.messages.iter().map(|m| m.topic.as_str()).collect();
            t.sort_unstable();
            t.dedup();
            t
        };
        return Err(AnalyzeError::Input(format!(
            "no messages on a topic ending in {:?} (topics in the bag: {seen:?})",
            topics.piezo
        )));
    }
    // Inputs in receipt order, as the node saw them.
    inputs.sort_by_key(|m| m.log_time);
    let started = Instant::now();
    let mut pipeline = Pipeline::new(params)?;
    let mut params = params.clone();
    let mut samples = Vec::with_capacity(piezo_count as usize);
    let mut summary = Summary {
        max_force_uncertainty: f64::NAN,
        ..Summary::default()
    };
    let mut sum_sq = 0.0;
    for m in inputs {
        if m.type_name == ParameterEvent::TYPE_NAME {
            let event: ParameterEvent = decode(m)?;
            if Some(event.node.as_str()) != bag.scene_node() {
                continue;
            }
            let changes: Vec<(&str, crate::scene::ParamValue)> = event
                .changed_parameters
                .iter()
                .filter(|p| !matches!(p.name.as_str(), "tier" | "record" | "use_sim_time"))
                .filter_map(|p| p.value.to_scene().map(|v| (p.name.as_str(), v)))
                .collect();
            if changes.is_empty() {
                continue;
            }
            let mut next = params.clone();
            match next
                .set_many(changes)
                .map_err(|e| e.to_string())
                .and_then(|()| pipeline.set_params(&next).map_err(|e| e.to_string()))
            {
                Ok(_) => {
                    params = next;
                    summary.parameter_changes += 1;
                }
                Err(why) => tracing::warn!(
                    "a recorded parameter change (log time {}) does not apply: {why}",
                    m.log_time
                ),
            }
            continue;
        }
        if m.type_name == FluidPressure::TYPE_NAME {
            summary.pressure_messages += 1;
            let p: FluidPressure = decode(m)?;
            if let PressureUpdate::Rejected(why) = pipeline.on_pressure(&p) {
                tracing::warn!("{why}");
            }
            continue;
        }
        let j: JointState = decode(m)?;
        let Outputs {
            estimate: e, event, ..
        } = pipeline.on_piezo(&j);
        summary.samples += 1;
        if e.valid {
            summary.valid += 1;
            // f64::max keeps the number over a NaN (no sigma: stays NaN).
            summary.max_force_uncertainty = summary.max_force_uncertainty.max(e.force_uncertainty);
        }
        if e.status == ForceEstimate::PAST_FORCE_MAXIMUM {
            summary.past_force_maximum += 1;
        }
        let key = (j.header.stamp.sec, j.header.stamp.nanosec);
        let live_force = live
            .get_mut(&key)
            .and_then(|v| (!v.is_empty()).then(|| v.remove(0)));
        if let (Some(l), true) = (live_force, e.valid) {
            let d = (l - e.force).abs();
            summary.compared += 1;
            summary.max_force_difference = summary.max_force_difference.max(d);
            sum_sq += d * d;
        }
        samples.push(Sample {
            log_time: m.log_time,
            stamp: j.header.stamp.to_secs_f64(),
            estimate: e,
            live_force,
            event,
        });
        progress(summary.samples, piezo_count);
    }
    let elapsed = started.elapsed();
    summary.events = pipeline.events().summary().clone();
    summary.rms_force_difference = if summary.compared > 0 {
        (sum_sq / summary.compared as f64).sqrt()
    } else {
        0.0
    };
    summary.seconds = elapsed.as_secs_f64();
    summary.seconds_per_million_samples =
        elapsed.as_secs_f64() * 1e6 / summary.samples.max(1) as f64;
    Ok((samples, summary))
}

fn decode<M: serde::de::DeserializeOwned + RosMessage>(m: &BagMessage) -> Result<M, AnalyzeError> {
    from_cdr(&m.data).map_err(|e| {
        AnalyzeError::Input(format!(
            "a {} message on {} (log time {}) does not decode: {e}",
            M::TYPE_NAME,
            m.topic,
            m.log_time
        ))
    })
}

/// CSV of the re-analysed samples.
pub fn write_csv(path: &Path, samples: &[Sample]) -> Result<(), AnalyzeError> {
    write_rows(path, None, &[("", samples)])
}

/// CSV of several recordings' samples, a first column `recording` naming
/// each row's (the name as given: no commas in it).
pub fn write_csv_named(path: &Path, blocks: &[(&str, &[Sample])]) -> Result<(), AnalyzeError> {
    write_rows(path, Some("recording,"), blocks)
}

fn write_rows(
    path: &Path,
    prefix: Option<&str>,
    blocks: &[(&str, &[Sample])],
) -> Result<(), AnalyzeError> {
    use std::io::Write;
    let io = |e: std::io::Error| AnalyzeError::Input(format!("{}: {e}", path.display()));
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(
        w,
        "{}log_time,stamp,deflection,force,contact_radius,stiffness,tension,pressure,tier,error_bound,force_error,force_uncertainty,valid,status,live_force",
        prefix.unwrap_or("")
    )
    .map_err(io)?;
    for (name, samples) in blocks {
        let lead = if prefix.is_some() {
            format!("{name},")
        } else {
            String::new()
        };
        for s in *samples {
            let e = &s.estimate;
            writeln!(
                w,
                "{lead}{},{:.9},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{},{},{},{}",
                s.log_time,
                s.stamp,
                e.deflection,
                e.force,
                e.contact_radius,
                e.stiffness,
                e.tension,
                e.pressure,
                e.tier,
                e.error_bound,
                e.force_error,
                // Empty without sigmas (NaN), as the events' CSV has it.
                if e.force_uncertainty.is_finite() {
                    format!("{:e}", e.force_uncertainty)
                } else {
                    String::new()
                },
                e.valid,
                e.status,
                s.live_force.map(|f| format!("{f:e}")).unwrap_or_default()
            )
            .map_err(io)?;
        }
    }
    w.flush().map_err(io)
}

/// A new bag in the same layout: the inputs and the node's parameter
/// changes as recorded, the re-analysed estimates, wrenches and contact
/// events, the calibration, and the scene used.
pub fn write_bag(
    path: &Path,
    bag: &Bag,
    params: &Params,
    topics: &Topics,
    samples: &[Sample],
) -> Result<(), AnalyzeError> {
    let mut rec = Recorder::create(
        path,
        RecorderOptions {
            // Offline there is no hot path: wait for the writer, never drop.
            block_when_full: true,
            flush_interval: Duration::from_secs(1),
            ..RecorderOptions::default()
        },
    )?;
    let reliable = OfferedQos::Reliable { depth: 1000 };
    let mut input_channels = HashMap::new();
    for m in &bag.messages {
        // The inputs, and the recorded parameter changes that `analyze`
        // applies (so the new bag analyses again as this one did).
        let parameter_event = m.type_name == ParameterEvent::TYPE_NAME
            && topic_matches(&m.topic, "/parameter_events");
        if topic_matches(&m.topic, &topics.piezo)
            || topic_matches(&m.topic, &topics.pressure)
            || parameter_event
        {
            if !input_channels.contains_key(&m.topic) {
                let type_name = if parameter_event {
                    ParameterEvent::TYPE_NAME
                } else if m.type_name == JointState::TYPE_NAME {
                    JointState::TYPE_NAME
                } else {
                    FluidPressure::TYPE_NAME
                };
                let schema = schema_text(type_name)
                    .ok_or_else(|| RecordError::UnknownType(type_name.into()))?;
                input_channels.insert(
                    m.topic.clone(),
                    rec.add_topic_raw(&m.topic, type_name, schema, type_hash(type_name), reliable)?,
                );
            }
            rec.record_payload(
                input_channels[&m.topic],
                m.log_time,
                m.publish_time,
                m.data.clone(),
            );
        }
    }
    let estimate = rec.add_topic::<ForceEstimate>("/force/estimate", reliable)?;
    let wrench = rec.add_topic::<WrenchStamped>("/force/wrench", reliable)?;
    let stiffness =
        rec.add_topic::<Stiffness>("/stiffness", OfferedQos::TransientLocal { depth: 1 })?;
    let events = rec
        .add_topic::<ContactEvent>("/contact_events", OfferedQos::TransientLocal { depth: 100 })?;
    let mut scene = vec![(
        SCENE_PARAMS_KEY.to_string(),
        params.to_yaml("bfp_force_node"),
    )];
    if let Some(node) = bag.scene_node() {
        scene.push((SCENE_FQN_KEY.to_string(), node.to_string()));
    }
    rec.metadata(SCENE_METADATA, scene.into_iter().collect())?;
    let pipeline = Pipeline::new(params)?;
    if let Ok(s) = pipeline.stiffness_now() {
        rec.record(
            stiffness,
            samples.first().map(|s| s.log_time).unwrap_or(0),
            0,
            &s,
        )?;
    }
    for s in samples {
        let stamp = s.estimate.header.stamp.to_nanos().max(0) as u64;
        rec.record(estimate, s.log_time, stamp, &s.estimate)?;
        if s.estimate.valid {
            let w = WrenchStamped::axial(s.estimate.header.clone(), s.estimate.force);
            rec.record(wrench, s.log_time, stamp, &w)?;
        }
        if let Some(event) = &s.event {
            rec.record(events, s.log_time, stamp, event)?;
        }
    }
    rec.finish()?;
    Ok(())
}
