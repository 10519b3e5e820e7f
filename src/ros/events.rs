//! The contact-event detector ([`crate::events`]) in ROS terms: a
//! ForceEstimate message in, a ContactEvent message out, the summary as
//! diagnostic key-values, and the JSON/CSV row of an event. The live node
//! and `bfp analyze` both go through these functions, so an event computed
//! offline from the same estimates is the same message, field for field.

use serde::Serialize;

use crate::events::{ContactEvent as Event, EventDetector, EventParams, Sample, Summary};
use crate::ros::msgs::{ContactEvent, ForceEstimate, Header, KeyValue, Time};

/// The detector's view of an estimate: its stamp, force, bound, calibration
/// uncertainty, contact radius and validity.
pub fn sample_of(e: &ForceEstimate) -> Sample {
    Sample {
        stamp_ns: e.header.stamp.to_nanos(),
        force: e.force,
        force_error: e.force_error,
        force_uncertainty: e.force_uncertainty,
        contact_radius: e.contact_radius,
        valid: e.valid,
    }
}

/// The message of an event; `frame_id` is the input's.
pub fn event_message(e: &Event, frame_id: &str) -> ContactEvent {
    ContactEvent {
        header: Header::new(Time::from_nanos(e.stamp_ns), frame_id),
        cycle: e.cycle,
        contact_start: Time::from_nanos(e.contact_start_ns),
        contact_end: Time::from_nanos(e.contact_end_ns),
        contact_duration: e.contact_duration,
        compressive_force: e.compressive_force,
        compressive_force_error: e.compressive_force_error,
        compressive_force_uncertainty: e.compressive_force_uncertainty,
        contact_radius: e.contact_radius,
        bond: e.bond,
        rupture_stamp: e.rupture_ns.map(Time::from_nanos).unwrap_or(Time::ZERO),
        rupture_force: e.rupture_force,
        rupture_force_error: e.rupture_force_error,
        rupture_force_uncertainty: e.rupture_force_uncertainty,
        loading_rate: e.loading_rate,
        loading_rate_error: e.loading_rate_error,
        clamp_force: e.clamp_force,
        clamp_force_error: e.clamp_force_error,
        clamp_force_uncertainty: e.clamp_force_uncertainty,
        lifetime: e.lifetime,
        noise: e.noise,
        baseline: e.baseline,
        samples: e.samples,
        invalid_samples: e.invalid_samples,
    }
}

/// The detector fed with ForceEstimate messages, giving ContactEvent messages.
#[derive(Clone, Debug)]
pub struct Events {
    detector: EventDetector,
}

impl Events {
    pub fn new(params: EventParams) -> Events {
        Events {
            detector: EventDetector::new(params),
        }
    }

    /// New parameters (the baseline is measured anew; counts go on).
    pub fn set_params(&mut self, params: EventParams) {
        self.detector.set_params(params);
    }

    /// One estimate (as published); the event of a cycle it ends.
    pub fn push(&mut self, e: &ForceEstimate) -> Option<ContactEvent> {
        self.detector
            .push(sample_of(e))
            .map(|ev| event_message(&ev, &e.header.frame_id))
    }

    pub fn detector(&self) -> &EventDetector {
        &self.detector
    }

    pub fn summary(&self) -> &Summary {
        self.detector.summary()
    }

    /// The summary as `/diagnostics` key-values (SI; NaN before it means anything).
    pub fn diagnostic_values(&self) -> Vec<KeyValue> {
        let s = self.summary();
        let (lo, hi) = s.adhesion_frequency_interval();
        let (level, noise) = self.detector.baseline().unwrap_or((f64::NAN, f64::NAN));
        vec![
            KeyValue::new("event_state", self.detector.phase()),
            KeyValue::new("event_baseline", level),
            KeyValue::new("event_noise", noise),
            KeyValue::new("event_cycles", s.cycles),
            KeyValue::new("event_bonds", s.bonds),
            KeyValue::new("event_ruptures", s.ruptures),
            KeyValue::new("event_clamps", s.clamps),
            KeyValue::new("event_discarded", s.discarded),
            KeyValue::new("adhesion_frequency", s.adhesion_frequency()),
            KeyValue::new("adhesion_frequency_wilson95_low", lo),
            KeyValue::new("adhesion_frequency_wilson95_high", hi),
            KeyValue::new("median_rupture_force", s.median_rupture_force()),
            KeyValue::new("mean_contact_area", s.mean_contact_area()),
            KeyValue::new("mean_contact_duration", s.mean_contact_duration()),
            KeyValue::new("bonds_per_contact", s.bonds_per_contact()),
        ]
    }
}

/// One line for the log: contact, impingement, bond, rupture, rate, clamp.
pub fn describe(m: &ContactEvent) -> String {
    let pn = |f: f64| f * 1e12;
    let mut s = format!(
        "contact {:.3} s at {:.2} pN, ",
        m.contact_duration,
        pn(m.compressive_force)
    );
    if !m.bond {
        s.push_str("no bond");
    } else if m.rupture_force.is_nan() {
        s.push_str("bond, no rupture seen");
    } else {
        s.push_str(&format!(
            "bond, rupture at {:.2} pN, loading rate {:.1} pN/s",
            pn(m.rupture_force),
            pn(m.loading_rate)
        ));
        if m.clamp_force.is_finite() {
            s.push_str(&format!(
                ", clamp {:.2} pN for {:.3} s",
                pn(m.clamp_force),
                m.lifetime
            ));
        }
    }
    s.push_str(&format!(" (noise {:.3} pN)", pn(m.noise)));
    s
}

/// A stamp in seconds, NaN for the zero stamp (a value that does not apply).
pub fn stamp_seconds(t: Time) -> f64 {
    if t == Time::ZERO {
        f64::NAN
    } else {
        t.to_secs_f64()
    }
}

/// One event as `bfp analyze --events` writes it (JSON object, CSV row):
/// the message's fields by name, stamps in seconds (`stamp` is the header's),
/// NaN (JSON null) where a value does not apply; and, last, the window its
/// lifetime was seen in (`min_lifetime`), which `bfp kinetics` reads.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EventRecord {
    pub stamp: f64,
    pub cycle: u32,
    pub contact_start: f64,
    pub contact_end: f64,
    pub contact_duration: f64,
    pub compressive_force: f64,
    pub compressive_force_error: f64,
    pub compressive_force_uncertainty: f64,
    pub contact_radius: f64,
    pub bond: bool,
    pub rupture_stamp: f64,
    pub rupture_force: f64,
    pub rupture_force_error: f64,
    pub rupture_force_uncertainty: f64,
    pub loading_rate: f64,
    pub loading_rate_error: f64,
    pub clamp_force: f64,
    pub clamp_force_error: f64,
    pub clamp_force_uncertainty: f64,
    pub lifetime: f64,
    pub noise: f64,
    pub baseline: f64,
    pub samples: u32,
    pub invalid_samples: u32,
    /// The detector's `event_clamp_min_duration` the event was found with
    /// (s): the lower end of the observable window of clamp lifetimes. Not
    /// a message field: the recording's parameter.
    pub min_lifetime: f64,
}

/// The columns of [`EventRecord`], in order.
pub const EVENT_COLUMNS: &[&str] = &[
    "stamp",
    "cycle",
    "contact_start",
    "contact_end",
    "contact_duration",
    "compressive_force",
    "compressive_force_error",
    "compressive_force_uncertainty",
    "contact_radius",
    "bond",
    "rupture_stamp",
    "rupture_force",
    "rupture_force_error",
    "rupture_force_uncertainty",
    "loading_rate",
    "loading_rate_error",
    "clamp_force",
    "clamp_force_error",
    "clamp_force_uncertainty",
    "lifetime",
    "noise",
    "baseline",
    "samples",
    "invalid_samples",
    "min_lifetime",
];

impl EventRecord {
    /// `m` found with the detector's `event_clamp_min_duration` =
    /// `min_lifetime` (s).
    pub fn of(m: &ContactEvent, min_lifetime: f64) -> EventRecord {
        EventRecord {
            stamp: stamp_seconds(m.header.stamp),
            cycle: m.cycle,
            contact_start: stamp_seconds(m.contact_start),
            contact_end: stamp_seconds(m.contact_end),
            contact_duration: m.contact_duration,
            compressive_force: m.compressive_force,
            compressive_force_error: m.compressive_force_error,
            compressive_force_uncertainty: m.compressive_force_uncertainty,
            contact_radius: m.contact_radius,
            bond: m.bond,
            rupture_stamp: stamp_seconds(m.rupture_stamp),
            rupture_force: m.rupture_force,
            rupture_force_error: m.rupture_force_error,
            rupture_force_uncertainty: m.rupture_force_uncertainty,
            loading_rate: m.loading_rate,
            loading_rate_error: m.loading_rate_error,
            clamp_force: m.clamp_force,
            clamp_force_error: m.clamp_force_error,
            clamp_force_uncertainty: m.clamp_force_uncertainty,
            lifetime: m.lifetime,
            noise: m.noise,
            baseline: m.baseline,
            samples: m.samples,
            invalid_samples: m.invalid_samples,
            min_lifetime,
        }
    }

    /// The CSV row (stamps with 9 decimals, numbers in full precision, NaN
    /// as an empty field), in the order of [`EVENT_COLUMNS`].
    pub fn csv_row(&self) -> String {
        let x = |v: f64| {
            if v.is_finite() {
                format!("{v:e}")
            } else {
                String::new()
            }
        };
        let t = |v: f64| {
            if v.is_finite() {
                format!("{v:.9}")
            } else {
                String::new()
            }
        };
        [
            t(self.stamp),
            self.cycle.to_string(),
            t(self.contact_start),
            t(self.contact_end),
            x(self.contact_duration),
            x(self.compressive_force),
            x(self.compressive_force_error),
            x(self.compressive_force_uncertainty),
            x(self.contact_radius),
            self.bond.to_string(),
            t(self.rupture_stamp),
            x(self.rupture_force),
            x(self.rupture_force_error),
            x(self.rupture_force_uncertainty),
            x(self.loading_rate),
            x(self.loading_rate_error),
            x(self.clamp_force),
            x(self.clamp_force_error),
            x(self.clamp_force_uncertainty),
            x(self.lifetime),
            x(self.noise),
            x(self.baseline),
            self.samples.to_string(),
            self.invalid_samples.to_string(),
            x(self.min_lifetime),
        ]
        .join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_name_every_message_field_and_stamps_are_seconds() {
        use crate::ros::msgs::RosMessage;
        let fields: Vec<&str> = ContactEvent::DESCRIPTION
            .fields
            .iter()
            .map(|f| f.name)
            .collect();
        // Every message field but the header is a column; `stamp` is the
        // header's, and the last column the recording's window.
        assert_eq!(EVENT_COLUMNS[0], "stamp");
        let n = EVENT_COLUMNS.len();
        assert_eq!(&EVENT_COLUMNS[1..n - 1], &fields[1..]);
        assert_eq!(EVENT_COLUMNS[n - 1], "min_lifetime");
        let m = ContactEvent {
            header: Header::new(
                Time {
                    sec: 5,
                    nanosec: 500_000_000,
                },
                "",
            ),
            rupture_stamp: Time::ZERO,
            rupture_force: f64::NAN,
            ..Default::default()
        };
        let r = EventRecord::of(&m, 0.02);
        assert_eq!(r.stamp, 5.5);
        assert!(r.rupture_stamp.is_nan());
        let json = serde_json::to_value(&r).unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut want = EVENT_COLUMNS.to_vec();
        want.sort();
        let mut got = keys.clone();
        got.sort();
        assert_eq!(got, want);
        assert!(json["rupture_force"].is_null());
        assert_eq!(r.csv_row().split(',').count(), EVENT_COLUMNS.len());
    }
}
