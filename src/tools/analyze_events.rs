//! Contact events offline (`bfp analyze --events`): the node's own detector
//! ([`crate::ros::events::Events`]) run again, either over the estimates a
//! recording holds (what the node published, so the events are the live
//! ones exactly) or over a re-analysis with another tier (the events of
//! [`crate::tools::analyze::analyze`]'s samples); and the live events the
//! recording holds, to compare.

use std::path::Path;

use crate::events::Summary;
use crate::record::Bag;
use crate::ros::events::{EventRecord, Events, EVENT_COLUMNS};
use crate::ros::msgs::{from_cdr, ContactEvent, ForceEstimate, RosMessage};
use crate::scene::Params;
use crate::tools::analyze::{AnalyzeError, Sample, Topics};

/// Where the estimates the events come from came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The `force/estimate` messages the node recorded.
    Recorded,
    /// A re-analysis of the recorded inputs.
    Reanalysed,
}

/// The events of a recording, with their summary and the comparison with
/// the live ones recorded.
#[derive(Clone, Debug)]
pub struct EventsReport {
    pub source: Source,
    pub events: Vec<ContactEvent>,
    pub summary: Summary,
    /// The `contact_events` the node recorded live.
    pub recorded: Vec<ContactEvent>,
}

impl EventsReport {
    /// How many of the events equal the recorded live event of the same
    /// cycle number, field for field (NaN equal to NaN).
    pub fn matching_recorded(&self) -> usize {
        self.events
            .iter()
            .filter(|e| {
                self.recorded
                    .iter()
                    .any(|r| r.cycle == e.cycle && same_event(r, e))
            })
            .count()
    }
}

/// Field-for-field equality, NaN equal to NaN (the serialised bytes).
pub fn same_event(a: &ContactEvent, b: &ContactEvent) -> bool {
    crate::ros::msgs::to_cdr(a).ok() == crate::ros::msgs::to_cdr(b).ok()
}

fn topic_matches(topic: &str, suffix: &str) -> bool {
    topic == suffix || topic.ends_with(&format!("/{}", suffix.trim_start_matches('/')))
}

fn decode<M: serde::de::DeserializeOwned + RosMessage>(
    m: &crate::record::BagMessage,
) -> Result<M, AnalyzeError> {
    from_cdr(&m.data).map_err(|e| {
        AnalyzeError::Input(format!(
            "a {} message on {} (log time {}) does not decode: {e}",
            M::TYPE_NAME,
            m.topic,
            m.log_time
        ))
    })
}

/// The number of recorded `force/estimate` messages.
pub fn recorded_estimate_count(bag: &Bag, topics: &Topics) -> usize {
    bag.messages
        .iter()
        .filter(|m| topic_matches(&m.topic, &topics.estimate))
        .count()
}

/// The live events the recording holds, in file order.
pub fn recorded_events(bag: &Bag, topics: &Topics) -> Result<Vec<ContactEvent>, AnalyzeError> {
    bag.messages
        .iter()
        .filter(|m| topic_matches(&m.topic, &topics.events))
        .map(|m| {
            if m.type_name != ContactEvent::TYPE_NAME {
                return Err(AnalyzeError::Input(format!(
                    "topic {} has type {:?}, expected {}",
                    m.topic,
                    m.type_name,
                    ContactEvent::TYPE_NAME
                )));
            }
            decode(m)
        })
        .collect()
}

/// The detector over the recorded estimates, in the order the node
/// published (and recorded) them, with `params`' `event_*` parameters.
pub fn from_recorded_estimates(
    bag: &Bag,
    params: &Params,
    topics: &Topics,
) -> Result<EventsReport, AnalyzeError> {
    let mut events = Events::new(params.events);
    let mut out = Vec::new();
    for m in &bag.messages {
        if !topic_matches(&m.topic, &topics.estimate) {
            continue;
        }
        if m.type_name != ForceEstimate::TYPE_NAME {
            return Err(AnalyzeError::Input(format!(
                "topic {} has type {:?}, expected {}",
                m.topic,
                m.type_name,
                ForceEstimate::TYPE_NAME
            )));
        }
        let e: ForceEstimate = decode(m)?;
        out.extend(events.push(&e));
    }
    Ok(EventsReport {
        source: Source::Recorded,
        events: out,
        summary: events.summary().clone(),
        recorded: recorded_events(bag, topics)?,
    })
}

/// A re-analysis's samples and summary.
pub type Reanalysis = (Vec<Sample>, crate::tools::analyze::Summary);

/// A recording's events as `bfp analyze --events` finds them, the one way
/// (`bfp kinetics` on a recording too): from the recorded estimates when the
/// bag has them and no tier was asked for (`reanalyse` false), else from a
/// re-analysis with `params`' tier. With `need_samples` the recording is
/// re-analysed in any case (for a new bag, `-o`), the events still
/// from the recorded estimates when they would be; the re-analysis's
/// samples and summary come back when there was one.
pub fn find_events(
    bag: &Bag,
    params: &Params,
    topics: &Topics,
    reanalyse: bool,
    need_samples: bool,
) -> Result<(EventsReport, Option<Reanalysis>), AnalyzeError> {
    let recorded_source = !reanalyse && recorded_estimate_count(bag, topics) > 0;
    if recorded_source && !need_samples {
        return Ok((from_recorded_estimates(bag, params, topics)?, None));
    }
    let (samples, summary) = crate::tools::analyze::analyze(bag, params, topics, |_, _| {})?;
    let report = if recorded_source {
        from_recorded_estimates(bag, params, topics)?
    } else {
        from_reanalysis(bag, &samples, summary.events.clone(), topics)?
    };
    Ok((report, Some((samples, summary))))
}

/// The events of a re-analysis (each sample's, in order).
pub fn from_reanalysis(
    bag: &Bag,
    samples: &[Sample],
    summary: Summary,
    topics: &Topics,
) -> Result<EventsReport, AnalyzeError> {
    Ok(EventsReport {
        source: Source::Reanalysed,
        events: samples.iter().filter_map(|s| s.event.clone()).collect(),
        summary,
        recorded: recorded_events(bag, topics)?,
    })
}

/// The events as CSV (the columns of [`EVENT_COLUMNS`]; stamps in s),
/// found with clamp window `min_lifetime` (s).
pub fn write_csv(
    path: &Path,
    events: &[ContactEvent],
    min_lifetime: f64,
) -> Result<(), AnalyzeError> {
    use std::io::Write;
    let io = |e: std::io::Error| AnalyzeError::Input(format!("{}: {e}", path.display()));
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(w, "{}", EVENT_COLUMNS.join(",")).map_err(io)?;
    for e in events {
        writeln!(w, "{}", EventRecord::of(e, min_lifetime).csv_row()).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// The events as JSON rows, found with clamp window `min_lifetime` (s).
pub fn records(events: &[ContactEvent], min_lifetime: f64) -> Vec<EventRecord> {
    events
        .iter()
        .map(|e| EventRecord::of(e, min_lifetime))
        .collect()
}
