//! Which changed documents are due for a check. Editors send a change per keystroke;
//! checking each would queue stale work. A document is checked once its changes have
//! paused for [`QUIET`], or at the latest [`MAX_WAIT`] after the first change not yet
//! checked, and always for its latest text.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Changes closer together than this are one edit.
pub const QUIET: Duration = Duration::from_millis(150);
/// Typing without pause is still checked this often.
pub const MAX_WAIT: Duration = Duration::from_millis(1000);

#[derive(Default)]
pub struct Pending {
    /// Per document: the first and the last change not yet checked.
    docs: BTreeMap<String, (Instant, Instant)>,
}

impl Pending {
    pub fn changed(&mut self, uri: &str, now: Instant) {
        self.docs
            .entry(uri.to_string())
            .and_modify(|(_, last)| *last = now)
            .or_insert((now, now));
    }

    /// Forget a document (closed, or checked at once).
    pub fn remove(&mut self, uri: &str) {
        self.docs.remove(uri);
    }

    fn due_at(first: Instant, last: Instant) -> Instant {
        (last + QUIET).min(first + MAX_WAIT)
    }

    /// When the next document falls due, if any is pending.
    pub fn next_due(&self) -> Option<Instant> {
        self.docs.values().map(|&(f, l)| Self::due_at(f, l)).min()
    }

    /// The documents due at `now`, removed from the pending set (in URI order).
    pub fn take_due(&mut self, now: Instant) -> Vec<String> {
        let due: Vec<String> = self
            .docs
            .iter()
            .filter(|(_, (f, l))| Self::due_at(*f, *l) <= now)
            .map(|(u, _)| u.clone())
            .collect();
        for u in &due {
            self.docs.remove(u);
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_of_changes_is_due_once_after_it_pauses() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        let mut p = Pending::default();
        for n in [0, 40, 80, 120] {
            p.changed("a", ms(n));
            assert!(p.take_due(ms(n)).is_empty());
        }
        assert_eq!(p.next_due(), Some(ms(120) + QUIET));
        assert!(p.take_due(ms(269)).is_empty());
        assert_eq!(p.take_due(ms(270)), ["a"]);
        assert_eq!(p.next_due(), None);
    }

    #[test]
    fn typing_without_pause_is_checked_at_the_latest_after_max_wait() {
        let t0 = Instant::now();
        let mut p = Pending::default();
        let mut checked = Vec::new();
        for n in (0..2500).step_by(50) {
            let now = t0 + Duration::from_millis(n);
            p.changed("a", now);
            if !p.take_due(now).is_empty() {
                checked.push(n);
            }
        }
        assert_eq!(checked, [1000, 2050]);
    }

    #[test]
    fn documents_fall_due_independently() {
        let t0 = Instant::now();
        let mut p = Pending::default();
        p.changed("b", t0);
        p.changed("a", t0 + Duration::from_millis(100));
        assert_eq!(p.take_due(t0 + QUIET), ["b"]);
        p.remove("a");
        assert_eq!(p.next_due(), None);
    }
}
