//! A device repeating one value for too long (a stuck ADC, a hung tracker or receiver): a
//! reading equal to the previous one is refused once the value has stood for longer than the
//! limit (docs/devices.md "Frozen devices"). Time is an argument (TAI ns), as everywhere in
//! the pure crates.

/// Watches one device's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreezeWatch<T> {
    last: Option<T>,
    since_ns: i64,
    limit_ns: i64,
}

impl<T: PartialEq + Copy> FreezeWatch<T> {
    /// A watch refusing a value that has stood for more than `limit_s` seconds.
    pub fn new(limit_s: f64) -> FreezeWatch<T> {
        FreezeWatch {
            last: None,
            since_ns: i64::MIN,
            limit_ns: (limit_s * 1e9).round() as i64,
        }
    }

    /// Whether `value` read at `t_ns` is frozen: the same as the value first seen more than
    /// the limit before. A new value restarts the clock.
    pub fn is_frozen(&mut self, value: T, t_ns: i64) -> bool {
        if self.last == Some(value) {
            return t_ns.saturating_sub(self.since_ns) > self.limit_ns;
        }
        self.last = Some(value);
        self.since_ns = t_ns;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn a_value_standing_longer_than_the_limit_is_frozen_until_it_changes() {
        let mut watch = FreezeWatch::new(3.0);
        let frozen: Vec<bool> = [1, 1, 1, 1, 1, 1, 2, 2]
            .iter()
            .enumerate()
            .map(|(k, v)| watch.is_frozen(*v, k as i64 * S))
            .collect();
        // First seen at 0 s; 1..3 s are within the limit, 4 s and 5 s beyond it.
        assert_eq!(
            frozen,
            [false, false, false, false, true, true, false, false]
        );
    }
}
