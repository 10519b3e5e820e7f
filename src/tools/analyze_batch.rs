//! Many recordings at once (`bfp analyze IN...`, `bfp kinetics` on MCAP
//! files): each recording analysed as `bfp analyze` analyses one
//! ([`analyze_one`]), the batch spread over the current rayon pool
//! ([`analyze_all`]), results in input order, so they do not depend on the
//! thread count. Also a synthetic session of contact cycles written as the
//! node's recorder writes its inputs ([`write_session`]), and the batch
//! benchmark of `bfp bench --batch` ([`bench`]).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::model::{SolveOptions, Solver};
use crate::noise::Noise;
use crate::record::{Bag, OfferedQos, Recorder, RecorderOptions, SCENE_METADATA, SCENE_PARAMS_KEY};
use crate::ros::msgs::{FluidPressure, Header, JointState, Time};
use crate::scene::{ParamValue, Params};
use crate::tools::analyze::{self, AnalyzeError, Sample, Summary, Topics};
use crate::tools::analyze_events::{self, EventsReport};

/// What to do with each recording.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// A scene file instead of the one stored in each bag.
    pub params: Option<PathBuf>,
    /// The tier asked for (`None`: exact; with `events`, the recorded
    /// estimates when the bag has them).
    pub tier: Option<String>,
    pub topics: Topics,
    /// The contact events instead of the forces.
    pub events: bool,
    /// Keep the re-analysed samples (for a CSV, a bag or a figure).
    pub keep_samples: bool,
}

/// One recording's result.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub path: PathBuf,
    /// The scene used (tier set).
    pub params: Params,
    /// The re-analysis's summary (None for events from the recorded
    /// estimates).
    pub summary: Option<Summary>,
    /// With [`Request::events`].
    pub events: Option<EventsReport>,
    /// With [`Request::keep_samples`] and a re-analysis.
    pub samples: Vec<Sample>,
}

/// The scene of `bag` (or `request.params`) with the tier asked for.
pub fn params_for(bag: &Bag, request: &Request) -> Result<Params, AnalyzeError> {
    let mut params = analyze::scene_params(bag, request.params.as_deref())?;
    let tier = request.tier.clone().unwrap_or_else(|| "exact".to_string());
    params.set("tier", ParamValue::String(tier))?;
    Ok(params)
}

/// One recording (already read), as `bfp analyze` does it.
pub fn analyze_bag(path: &Path, bag: &Bag, request: &Request) -> Result<Outcome, AnalyzeError> {
    let params = params_for(bag, request)?;
    let mut out = Outcome {
        path: path.to_path_buf(),
        params,
        summary: None,
        events: None,
        samples: Vec::new(),
    };
    if request.events {
        let (report, reanalysis) = analyze_events::find_events(
            bag,
            &out.params,
            &request.topics,
            request.tier.is_some(),
            request.keep_samples,
        )?;
        out.events = Some(report);
        if let Some((samples, summary)) = reanalysis {
            out.samples = samples;
            out.summary = Some(summary);
        }
    } else {
        let (samples, summary) = analyze::analyze(bag, &out.params, &request.topics, |_, _| {})?;
        if request.keep_samples {
            out.samples = samples;
        }
        out.summary = Some(summary);
    }
    Ok(out)
}

/// One recording from its file.
pub fn analyze_one(path: &Path, request: &Request) -> Result<Outcome, AnalyzeError> {
    let bag = Bag::read(path)?;
    analyze_bag(path, &bag, request)
}

/// Every recording on the current rayon pool (`pool.install` picks the
/// thread count); `done` hears of each finished one. Results in input order.
pub fn analyze_all(
    files: &[PathBuf],
    request: &Request,
    done: &(dyn Fn() + Sync),
) -> Vec<Result<Outcome, AnalyzeError>> {
    use rayon::prelude::*;
    files
        .par_iter()
        .map(|f| {
            let r = analyze_one(f, request);
            done();
            r
        })
        .collect()
}

/// One contact cycle of [`write_session`]: the retraction's loading rate
/// (N/s) and, with a bond, its rupture force (N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleSpec {
    pub loading_rate: f64,
    pub rupture_force: Option<f64>,
}

/// Random cycles: loading rates 100, 300 or 1000 pN/s, a bond in 60 % of
/// them, rupture forces from a Bell bond (x_beta 0.5 nm, k_off 1 /s at
/// 298.15 K, by inverse transform), capped at 50 pN.
pub fn random_cycles(n: usize, seed: u64) -> Vec<CycleSpec> {
    let mut rng = Noise::new(seed);
    let kt = crate::kinetics::BOLTZMANN * crate::kinetics::DEFAULT_TEMPERATURE;
    let (x, k0) = (0.5e-9, 1.0);
    (0..n)
        .map(|_| {
            let r = [100e-12, 300e-12, 1000e-12][(rng.uniform() * 3.0).min(2.0) as usize];
            let bond = rng.uniform() < 0.6;
            let u = rng.uniform().max(1e-300);
            let f = (1.0 - x * r * u.ln() / (k0 * kt)).ln() * kt / x;
            CycleSpec {
                loading_rate: r,
                rupture_force: bond.then_some(f.min(50e-12)),
            }
        })
        .collect()
}

/// A recording of the node's inputs only (scene metadata, one pressure, the
/// piezo at 1 kHz with 1 nm of tracking noise), so `bfp analyze` re-analyses
/// it: 0.5 s at rest, then per cycle an approach at 2000 pN/s to -20 pN,
/// 0.2 s held, the retraction at its loading rate through 0 and, with a
/// bond, on to the rupture; 0.3 s at rest after each. The piezo follows the
/// model's own displacement of each force (exact solves on a 0.25 pN grid,
/// linear between). Returns the number of piezo samples.
pub fn write_session(
    path: &Path,
    params: &Params,
    cycles: &[CycleSpec],
    seed: u64,
) -> Result<u64, AnalyzeError> {
    const PN: f64 = 1e-12;
    let dt = 1e-3;
    let mut forces = vec![0.0; 500];
    for c in cycles {
        let mut k = 0.0;
        loop {
            let f = -2000.0 * PN * (k + 0.5) * dt;
            if f <= -20.0 * PN {
                break;
            }
            forces.push(f);
            k += 1.0;
        }
        forces.extend(std::iter::repeat_n(-20.0 * PN, 200));
        let mut k = 0.0;
        loop {
            let f = -20.0 * PN + c.loading_rate * (k + 0.5) * dt;
            k += 1.0;
            match c.rupture_force {
                _ if f < 0.0 => forces.push(f),
                Some(rupture) if f <= rupture => forces.push(f),
                _ => break,
            }
        }
        forces.extend(std::iter::repeat_n(0.0, 300));
    }
    let top = forces.iter().copied().fold(0.0, f64::max) / PN;
    let solver = Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions::default(),
    )?;
    let grid = (-100..=(4.0 * top).ceil() as i64 + 4)
        .map(|i| {
            let f = i as f64 * 0.25 * PN;
            Ok((f, solver.solve_force(f)?.displacement))
        })
        .collect::<Result<Vec<(f64, f64)>, crate::model::ModelError>>()?;
    let x_of = |f: f64| {
        let i = grid.partition_point(|g| g.0 < f).clamp(1, grid.len() - 1);
        let (a, b) = (grid[i - 1], grid[i]);
        a.1 + (f - a.0) / (b.0 - a.0) * (b.1 - a.1)
    };
    let mut rec = Recorder::create(
        path,
        RecorderOptions {
            block_when_full: true,
            flush_interval: Duration::from_secs(1),
            ..RecorderOptions::default()
        },
    )?;
    let reliable = OfferedQos::Reliable { depth: 1000 };
    let p = rec.add_topic::<FluidPressure>("/pipette/pressure", reliable)?;
    let j = rec.add_topic::<JointState>("/piezo/position", reliable)?;
    rec.metadata(
        SCENE_METADATA,
        [(
            SCENE_PARAMS_KEY.to_string(),
            params.to_yaml("bfp_force_node"),
        )]
        .into(),
    )?;
    let t0 = 1_700_000_000_000_000_000i64;
    let pressure = FluidPressure {
        header: Header::new(Time::from_nanos(t0), "pipette"),
        fluid_pressure: params.pressure,
        variance: 0.0,
    };
    rec.record(p, 1_000, t0 as u64, &pressure)?;
    let mut rng = Noise::new(seed);
    for (i, f) in forces.iter().enumerate() {
        let stamp = t0 + i as i64 * 1_000_000;
        let msg = JointState {
            header: Header::new(Time::from_nanos(stamp), "piezo"),
            name: vec!["piezo".into()],
            position: vec![
                params.piezo_zero + params.piezo_sign * (x_of(*f) + 1e-9 * rng.gaussian()),
            ],
            ..Default::default()
        };
        rec.record(j, 2_000 + i as u64 * 1_000_000, stamp as u64, &msg)?;
    }
    rec.finish()?;
    Ok(forces.len() as u64)
}

/// What `bfp bench --batch` measured.
#[derive(Clone, Debug, Serialize)]
pub struct BatchBench {
    pub recordings: usize,
    /// Piezo samples in all (each re-analysed at the exact tier).
    pub samples: u64,
    /// Cores the machine reports (shared machines: see the load).
    pub cores: usize,
    pub seconds_jobs_1: f64,
    pub seconds_jobs_2: f64,
    /// seconds_jobs_1 / seconds_jobs_2.
    pub speedup: f64,
    /// The process's CPU time (user + system) over each run's wall time:
    /// the cores the run actually got (near 2 for --jobs 2 on two idle
    /// cores; less when other work shares them).
    pub cores_used_jobs_1: f64,
    pub cores_used_jobs_2: f64,
    /// The events and the summaries (but the timings) of both runs equal.
    pub identical: bool,
    pub events: usize,
}

/// Writes `recordings` sessions of `cycles` random cycles each into `dir`
/// and times `bfp analyze --events --tier exact` over them on 1 and on 2
/// threads (the same [`analyze_all`]); the files are removed after.
pub fn bench(dir: &Path, recordings: usize, cycles: usize) -> Result<BatchBench, AnalyzeError> {
    let params = Params::default();
    let mut files = Vec::new();
    let mut samples = 0;
    for k in 0..recordings {
        let f = dir.join(format!(
            "bfp-bench-batch-{}-{k:03}.mcap",
            std::process::id()
        ));
        samples += write_session(
            &f,
            &params,
            &random_cycles(cycles, 100 + k as u64),
            k as u64,
        )?;
        files.push(f);
    }
    let request = Request {
        tier: Some("exact".into()),
        events: true,
        ..Request::default()
    };
    let run = |jobs: usize| -> Result<(f64, f64, String, usize), AnalyzeError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| AnalyzeError::Input(format!("the thread pool: {e}")))?;
        let (started, cpu) = (Instant::now(), cpu_seconds());
        let out = pool.install(|| analyze_all(&files, &request, &|| {}));
        let seconds = started.elapsed().as_secs_f64();
        let cores_used = (cpu_seconds() - cpu) / seconds;
        let mut fingerprint = String::new();
        let mut events = 0;
        for o in out {
            let o = o?;
            let report = o.events.expect("events asked for");
            events += report.events.len();
            let mut summary = o.summary.expect("a re-analysis");
            summary.seconds = 0.0;
            summary.seconds_per_million_samples = 0.0;
            fingerprint.push_str(
                &serde_json::to_string(&(
                    analyze_events::records(&report.events, o.params.events.clamp_min_duration),
                    summary,
                ))
                .expect("serialisable"),
            );
        }
        Ok((seconds, cores_used, fingerprint, events))
    };
    let result = run(1).and_then(|one| run(2).map(|two| (one, two)));
    for f in &files {
        std::fs::remove_file(f).ok();
    }
    let ((s1, c1, f1, events), (s2, c2, f2, _)) = result?;
    Ok(BatchBench {
        recordings,
        samples,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        seconds_jobs_1: s1,
        seconds_jobs_2: s2,
        speedup: s1 / s2,
        cores_used_jobs_1: c1,
        cores_used_jobs_2: c2,
        identical: f1 == f2,
        events,
    })
}

/// User + system CPU time of this process so far (s).
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct it is given; RUSAGE_SELF is valid.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return f64::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}
