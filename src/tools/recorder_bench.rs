//! `bfp bench --recorder`: what the recorder sustains, how big a recording
//! grows, and how long the exact re-analysis of one takes.

use std::path::Path;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::record::{Bag, OfferedQos, RecordError, Recorder, RecorderOptions};
use crate::ros::msgs::{
    to_cdr, FluidPressure, ForceEstimate, Header, JointState, Time, WrenchStamped,
};
use crate::ros::pipeline::Pipeline;
use crate::scene::{Params, Tier};
use crate::tools::analyze::{self, Topics};

/// The figures of one run.
#[derive(Clone, Debug, Serialize)]
pub struct RecorderReport {
    /// Messages written (3 per piezo sample: JointState in, ForceEstimate
    /// and WrenchStamped out; plus a pressure every 100 samples).
    pub messages: u64,
    pub dropped: u64,
    pub messages_per_second: f64,
    /// CDR payload bytes per second taken in (uncompressed).
    pub payload_megabytes_per_second: f64,
    /// File bytes per second written (zstd chunks).
    pub file_megabytes_per_second: f64,
    /// File size of one minute at 1 kHz piezo input (MB).
    pub megabytes_per_minute_at_1khz: f64,
    /// `bfp analyze --tier exact` time per million piezo samples (s).
    pub analyze_exact_seconds_per_million: f64,
    pub analyze_table_seconds_per_million: f64,
}

/// Writes `samples` piezo samples' worth of the node's messages as fast as
/// the caller can queue them (blocking when full, to measure the writer, not
/// the queue), then re-analyses the file.
pub fn run(dir: &Path, samples: u64) -> Result<RecorderReport, analyze::AnalyzeError> {
    let path = dir.join("bfp-bench-recorder.mcap");
    let params = Params::default();
    let mut pipeline = Pipeline::new(&params)?;
    // Realistic payloads: the estimates of a 0..800 nm ramp.
    let ramp = |i: u64| 8e-7 * (i % 1000) as f64 / 1000.0;
    let inputs: Vec<(JointState, ForceEstimate, WrenchStamped)> = (0..1000)
        .map(|i| {
            let j = JointState {
                header: Header::new(Time::from_nanos(i as i64 * 1_000_000), "piezo"),
                name: vec!["piezo".into()],
                position: vec![ramp(i)],
                velocity: vec![],
                effort: vec![],
            };
            let out = pipeline.on_piezo(&j);
            let w = out
                .wrench
                .unwrap_or_else(|| WrenchStamped::axial(j.header.clone(), 0.0));
            (j, out.estimate, w)
        })
        .collect();
    let mut rec = Recorder::create(
        &path,
        RecorderOptions {
            block_when_full: true,
            ..RecorderOptions::default()
        },
    )?;
    let q = OfferedQos::Reliable { depth: 1000 };
    let piezo = rec.add_topic::<JointState>("/piezo/position", q)?;
    let pressure = rec.add_topic::<FluidPressure>("/pipette/pressure", q)?;
    let estimate = rec.add_topic::<ForceEstimate>("/force/estimate", q)?;
    let wrench = rec.add_topic::<WrenchStamped>("/force/wrench", q)?;
    rec.metadata(
        crate::record::SCENE_METADATA,
        [(
            crate::record::SCENE_PARAMS_KEY.to_string(),
            params.to_yaml("bfp_force_node"),
        )]
        .into(),
    )?;
    let sizes: Vec<usize> = inputs
        .iter()
        .map(|(j, e, w)| {
            let len = |r: Result<Vec<u8>, _>| r.map(|v: Vec<u8>| v.len()).unwrap_or(0);
            len(to_cdr(j)) + len(to_cdr(e)) + len(to_cdr(w))
        })
        .collect();
    let mut payload = 0usize;
    let started = Instant::now();
    for i in 0..samples {
        payload += sizes[(i % 1000) as usize];
        let t = i * 1_000_000;
        let (j, e, w) = &inputs[(i % 1000) as usize];
        if i % 100 == 0 {
            let p = FluidPressure {
                header: Header::new(Time::from_nanos(t as i64), ""),
                fluid_pressure: params.pressure,
                variance: 0.0,
            };
            rec.record(pressure, t, t, &p)?;
        }
        rec.record(piezo, t, t, j)?;
        rec.record(estimate, t + 1, t, e)?;
        rec.record(wrench, t + 1, t, w)?;
    }
    let summary = rec.finish()?;
    let elapsed = started.elapsed().max(Duration::from_nanos(1)).as_secs_f64();
    let bytes = std::fs::metadata(&path)
        .map_err(|source| RecordError::Io {
            path: path.clone(),
            source,
        })?
        .len() as f64;
    let bag = Bag::read(&path)?;
    let per_million = |tier: Tier| -> Result<f64, analyze::AnalyzeError> {
        let p = Params {
            tier,
            ..params.clone()
        };
        let (_, s) = analyze::analyze(&bag, &p, &Topics::default(), |_, _| {})?;
        Ok(s.seconds_per_million_samples)
    };
    let exact = per_million(Tier::Exact)?;
    let table = per_million(Tier::Table)?;
    std::fs::remove_file(&path).ok();
    Ok(RecorderReport {
        messages: summary.messages,
        dropped: summary.dropped,
        messages_per_second: summary.messages as f64 / elapsed,
        payload_megabytes_per_second: payload as f64 / 1e6 / elapsed,
        file_megabytes_per_second: bytes / 1e6 / elapsed,
        megabytes_per_minute_at_1khz: bytes / 1e6 * 60_000.0 / samples as f64,
        analyze_exact_seconds_per_million: exact,
        analyze_table_seconds_per_million: table,
    })
}
