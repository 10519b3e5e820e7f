//! Where a piezo sample's time goes inside the node: each sample is stamped
//! on a monotonic clock ([`mono_ns`]) when its DDS reader task takes it, when
//! the sample worker starts it, when the estimate is computed and when the
//! estimate's publish call returns. The differences, in microseconds, go
//! into fixed [`Histogram`]s (no allocation, no string per sample), whose
//! percentiles are read once per diagnostics period (`/diagnostics`: the
//! `hop_*_us_p50/p99/max` keys, docs/node.md).
//!
//! The histogram is log-linear: exact below 64 us, then 32 buckets per
//! octave (a bucket's width is at most 1/32 of its lower bound, about 3 %).
//! A percentile is the upper bound of the bucket it falls in, never more
//! than the maximum (kept exactly): p50 <= p99 <= max always holds.

use std::sync::OnceLock;
use std::time::Instant;

static EPOCH: OnceLock<Instant> = OnceLock::new();

/// Nanoseconds on a monotonic clock (since its first use in this process).
pub fn mono_ns() -> u64 {
    u64::try_from(EPOCH.get_or_init(Instant::now).elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// Values below this are their own bucket.
const LINEAR: u32 = 64;
/// log2 of the buckets per octave above [`LINEAR`].
const SUB_BITS: u32 = 5;
const SUB: u32 = 1 << SUB_BITS;
/// Octaves from 2^6 up to 2^32 us.
const OCTAVES: u32 = 32 - LINEAR.trailing_zeros();
const BUCKETS: usize = (LINEAR + OCTAVES * SUB) as usize;

fn bucket(us: u32) -> usize {
    if us < LINEAR {
        us as usize
    } else {
        let e = 31 - us.leading_zeros();
        let sub = (us >> (e - SUB_BITS)) & (SUB - 1);
        (LINEAR + (e - LINEAR.trailing_zeros()) * SUB + sub) as usize
    }
}

/// The smallest value of bucket `i` (as u64: the one past the last is 2^32).
fn bucket_low(i: usize) -> u64 {
    let i = i as u64;
    let linear = u64::from(LINEAR);
    if i < linear {
        i
    } else {
        let j = i - linear;
        let e = j / u64::from(SUB) + u64::from(LINEAR.trailing_zeros());
        let sub = j % u64::from(SUB);
        (1u64 << e) + (sub << (e - u64::from(SUB_BITS)))
    }
}

/// Percentiles of one hop (microseconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Summary {
    pub p50: u32,
    pub p99: u32,
    pub max: u32,
}

/// Counts of durations in microseconds, in fixed buckets.
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u32; BUCKETS]>,
    n: u64,
    max: u32,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: Box::new([0; BUCKETS]),
            n: 0,
            max: 0,
        }
    }
}

impl Histogram {
    /// Counts one duration of `us` microseconds.
    pub fn record_us(&mut self, us: u32) {
        let c = &mut self.counts[bucket(us)];
        *c = c.saturating_add(1);
        self.n += 1;
        self.max = self.max.max(us);
    }

    /// Counts the duration from `from_ns` to `to_ns` (monotonic ns; 0 if
    /// `to_ns` is earlier; more than 2^32 us saturates).
    pub fn record_span(&mut self, from_ns: u64, to_ns: u64) {
        let us = to_ns.saturating_sub(from_ns) / 1000;
        self.record_us(u32::try_from(us).unwrap_or(u32::MAX));
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// The `q`-quantile (0 < q <= 1): the upper bound of the bucket that
    /// holds the sample of rank ceil(q n), at most the maximum; None when
    /// empty.
    pub fn percentile(&self, q: f64) -> Option<u32> {
        if self.n == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0u64;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                let high = bucket_low(i + 1) - 1;
                return Some(u32::try_from(high).unwrap_or(u32::MAX).min(self.max));
            }
        }
        Some(self.max)
    }

    /// p50, p99 and max; None when empty.
    pub fn summary(&self) -> Option<Summary> {
        Some(Summary {
            p50: self.percentile(0.5)?,
            p99: self.percentile(0.99)?,
            max: self.max,
        })
    }

    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.n = 0;
        self.max = 0;
    }
}

/// The hops of the sample path, one histogram each.
#[derive(Clone, Default)]
pub struct Hops {
    /// The reader task took the message -> the worker starts the sample
    /// (the reader's own work, the queue, the samples ahead of it).
    pub queue: Histogram,
    /// The model's estimate (and wrench, event).
    pub compute: Histogram,
    /// The estimate's publish call (serialisation, the DDS write).
    pub publish: Histogram,
    /// The reader task took the message -> the estimate's publish returned.
    pub node: Histogram,
}

/// The names of the hops, as in the `/diagnostics` keys `hop_NAME_us_p50`.
pub const HOP_NAMES: [&str; 4] = ["queue", "compute", "publish", "node"];

impl Hops {
    /// The summaries in [`HOP_NAMES`] order.
    pub fn summaries(&self) -> [Option<Summary>; 4] {
        [
            self.queue.summary(),
            self.compute.summary(),
            self.publish.summary(),
            self.node.summary(),
        ]
    }

    pub fn clear(&mut self) {
        self.queue.clear();
        self.compute.clear();
        self.publish.clear();
        self.node.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_contiguous_and_cover_u32() {
        assert_eq!(bucket(0), 0);
        assert_eq!(bucket(63), 63);
        assert_eq!(bucket(64), 64);
        assert_eq!(bucket(u32::MAX), BUCKETS - 1);
        assert_eq!(bucket_low(BUCKETS), 1u64 << 32);
        for i in 0..BUCKETS {
            let (lo, hi) = (bucket_low(i), bucket_low(i + 1) - 1);
            assert!(lo <= hi, "bucket {i}");
            assert_eq!(bucket(lo as u32), i, "low of {i}");
            assert_eq!(bucket(hi as u32), i, "high of {i}");
            // At most 1/32 wide relative to the low bound (exact below 64).
            assert!(
                (i < 64 && lo == hi) || (hi - lo + 1) * 32 <= lo,
                "bucket {i}: {lo}..{hi}"
            );
        }
    }

    #[test]
    fn percentiles_match_exact_ones_within_a_bucket() {
        let mut h = Histogram::default();
        // A skewed, deterministic sample: mostly 100-400 us, a tail to 20 ms.
        let mut x = 12345u64;
        let mut values = Vec::new();
        for i in 0..20_000u64 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (x >> 33) % 300;
            let v = if i % 97 == 0 {
                1000 + (x >> 40) % 19_000
            } else {
                100 + r
            };
            values.push(v as u32);
            h.record_us(v as u32);
        }
        values.sort_unstable();
        let exact = |q: f64| values[((q * values.len() as f64).ceil() as usize).max(1) - 1];
        for q in [0.5, 0.9, 0.99, 0.999] {
            let got = h.percentile(q).unwrap();
            let want = exact(q);
            assert!(
                got >= want && got as f64 <= want as f64 * (1.0 + 1.0 / 32.0) + 1.0,
                "q {q}: {got} vs {want}"
            );
        }
        let s = h.summary().unwrap();
        assert_eq!(s.max, *values.last().unwrap());
        assert!(s.p50 <= s.p99 && s.p99 <= s.max);
        assert_eq!(h.count(), 20_000);
    }

    #[test]
    fn small_and_edge_cases() {
        let mut h = Histogram::default();
        assert_eq!(h.summary(), None);
        h.record_us(7);
        assert_eq!(
            h.summary(),
            Some(Summary {
                p50: 7,
                p99: 7,
                max: 7
            })
        );
        // The maximum caps a percentile that falls in its (wide) bucket.
        h.clear();
        for v in [100, 100, 100, 1_000_001] {
            h.record_us(v);
        }
        let s = h.summary().unwrap();
        // 100 us is in the bucket 100..=101 (2 us wide from 64 to 127).
        assert_eq!((s.p50, s.max), (101, 1_000_001));
        assert!(s.p99 <= s.max && s.p99 >= 1_000_001 - 1_000_001 / 32);
        // Spans: backwards is 0, huge saturates.
        h.clear();
        h.record_span(5_000, 1_000);
        h.record_span(0, u64::MAX);
        assert_eq!(h.percentile(0.5), Some(0));
        assert_eq!(h.summary().unwrap().max, u32::MAX);
        h.clear();
        assert_eq!(h.count(), 0);
        assert_eq!(h.percentile(0.99), None);
    }
}
