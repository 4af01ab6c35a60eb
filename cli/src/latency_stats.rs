//! Percentiles of latency samples.

use serde::Serialize;

/// p50 / p99 / max of a set of durations (µs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// Nearest-rank percentiles of `samples_ns`; `None` when empty.
pub fn percentiles(samples_ns: &[u64]) -> Option<Percentiles> {
    if samples_ns.is_empty() {
        return None;
    }
    let mut s = samples_ns.to_vec();
    s.sort_unstable();
    let rank = |q: f64| {
        let i = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
        s[i] as f64 / 1000.0
    };
    Some(Percentiles {
        p50_us: rank(0.50),
        p99_us: rank(0.99),
        max_us: *s.last().unwrap() as f64 / 1000.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let p = percentiles(&v).unwrap();
        assert_eq!(p.p50_us, 50.0);
        assert_eq!(p.p99_us, 99.0);
        assert_eq!(p.max_us, 100.0);
        assert_eq!(percentiles(&[7000]).unwrap().p99_us, 7.0);
        assert!(percentiles(&[]).is_none());
    }
}
