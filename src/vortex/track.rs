//! Tracking ids across detections, and the events between two detections.
//!
//! Two clusters of consecutive detections are *linked* when they share at least half the
//! members of the smaller of the two (and at least two). Each new cluster takes the id of the
//! linked earlier cluster it shares the most members with, matched greedily from the largest
//! overlap (ties by index); a new cluster without a link takes the id of the nearest unmatched
//! earlier cluster within a reach (a cluster whose members all changed, which the membership
//! cannot follow), and the others get new ids.
//!
//! The links give the events: a new cluster without a link is a *birth*, an earlier one without a
//! link a *death*; a new cluster linked to k > 1 earlier ones counts k − 1 *mergers*, an earlier
//! one linked to k > 1 new ones k − 1 *splits*. So a tracker that loses a cluster it should have
//! followed shows as a birth and a death at once, and a physical merger as a merger.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::Cluster;

/// Counts of tracking events.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Events {
    pub births: u64,
    pub deaths: u64,
    pub mergers: u64,
    pub splits: u64,
}

impl Events {
    pub fn add(&mut self, o: &Events) {
        self.births += o.births;
        self.deaths += o.deaths;
        self.mergers += o.mergers;
        self.splits += o.splits;
    }
    /// The four counts in the order of the metrics columns.
    pub fn counts(&self) -> [u64; 4] {
        [self.births, self.deaths, self.mergers, self.splits]
    }
}

/// Whether `shared` members make a link between clusters of `a` and `b` members.
fn linked(shared: usize, a: usize, b: usize) -> bool {
    shared >= 2 && 2 * shared >= a.min(b)
}

/// Every linked pair (shared members, index in `prev`, index in `new`), each new cluster's in
/// ascending order.
fn links(prev: &[&[u32]], new: &[&[u32]]) -> Vec<(usize, usize, usize)> {
    let mut owner: HashMap<u32, usize> = HashMap::new();
    for (a, p) in prev.iter().enumerate() {
        for &id in p.iter() {
            owner.insert(id, a);
        }
    }
    let mut links = vec![];
    for (b, n) in new.iter().enumerate() {
        let mut shared: HashMap<usize, usize> = HashMap::new();
        for id in n.iter() {
            if let Some(&a) = owner.get(id) {
                *shared.entry(a).or_default() += 1;
            }
        }
        let mut row: Vec<(usize, usize, usize)> = shared
            .into_iter()
            .filter(|&(a, s)| linked(s, prev[a].len(), n.len()))
            .map(|(a, s)| (s, a, b))
            .collect();
        row.sort_unstable();
        links.extend(row);
    }
    links
}

/// The events the links between `n_prev` and `n_new` clusters make, and how many links each
/// earlier and each new cluster has.
fn events_of(
    links: &[(usize, usize, usize)],
    n_prev: usize,
    n_new: usize,
) -> (Events, Vec<u64>, Vec<u64>) {
    let mut ev = Events::default();
    let (mut out_links, mut in_links) = (vec![0u64; n_prev], vec![0u64; n_new]);
    for &(_, a, b) in links {
        out_links[a] += 1;
        in_links[b] += 1;
    }
    for &k in &out_links {
        ev.deaths += u64::from(k == 0);
        ev.splits += k.saturating_sub(1);
    }
    for &k in &in_links {
        ev.births += u64::from(k == 0);
        ev.mergers += k.saturating_sub(1);
    }
    (ev, out_links, in_links)
}

/// The events between two sets of clusters given by their members (particle ids), however far
/// apart in time: the metrics rows' events, which leave out what came and went between them.
pub fn between(prev: &[Vec<u32>], new: &[&[u32]]) -> Events {
    let p: Vec<&[u32]> = prev.iter().map(|v| v.as_slice()).collect();
    events_of(&links(&p, new), prev.len(), new.len()).0
}

/// Sets `new[k].id` from `prev`, drawing fresh ids from `next_id`, and returns the events
/// between the two detections. A matched cluster keeps its Γ at birth.
pub fn assign(prev: &[Cluster], new: &mut [Cluster], reach: f64, next_id: &mut u64) -> Events {
    let p: Vec<&[u32]> = prev.iter().map(|c| c.ids.as_slice()).collect();
    let n: Vec<&[u32]> = new.iter().map(|c| c.ids.as_slice()).collect();
    let mut links = links(&p, &n);
    let (ev, out_links, in_links) = events_of(&links, prev.len(), new.len());
    // ids: the largest overlaps first, then the nearest within the reach for the unlinked
    links.sort_by(|x, y| y.0.cmp(&x.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut used_prev = vec![false; prev.len()];
    let mut matched: Vec<Option<usize>> = vec![None; new.len()];
    for &(_, a, b) in &links {
        if !used_prev[a] && matched[b].is_none() {
            used_prev[a] = true;
            matched[b] = Some(a);
        }
    }
    let mut pairs: Vec<(f64, usize, usize)> = vec![];
    for (a, p) in prev.iter().enumerate().filter(|(a, _)| out_links[*a] == 0) {
        for (b, n) in new.iter().enumerate().filter(|(b, _)| in_links[*b] == 0) {
            let d = (p.centre.0 - n.centre.0).hypot(p.centre.1 - n.centre.1);
            if d < reach {
                pairs.push((d, a, b));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    for (_, a, b) in pairs {
        if !used_prev[a] && matched[b].is_none() {
            used_prev[a] = true;
            matched[b] = Some(a);
        }
    }
    for (n, m) in new.iter_mut().zip(matched) {
        match m {
            Some(a) => {
                n.id = prev[a].id;
                n.born_gamma = prev[a].born_gamma;
            }
            None => {
                n.id = *next_id;
                *next_id += 1;
            }
        }
    }
    ev
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, id: u64, ids: std::ops::Range<u32>) -> Cluster {
        Cluster {
            id,
            centre: (x, y),
            ids: ids.collect(),
            ..Default::default()
        }
    }

    #[test]
    fn keeps_ids_of_nearby_clusters() {
        // no shared members: the reach decides
        let prev = vec![at(0.0, 0.0, 7, 0..5), at(1.0, 0.0, 9, 5..10)];
        let mut new = vec![
            at(1.05, 0.0, 0, 20..25),
            at(5.0, 5.0, 0, 30..35),
            at(0.02, 0.0, 0, 40..45),
        ];
        let mut next = 10;
        let ev = assign(&prev, &mut new, 0.2, &mut next);
        assert_eq!(new.iter().map(|c| c.id).collect::<Vec<_>>(), vec![9, 10, 7]);
        assert_eq!(next, 11);
        // nothing shared: every new cluster a birth, every old one a death
        assert_eq!(ev.counts(), [3, 2, 0, 0]);
    }

    #[test]
    fn members_give_the_events() {
        let mut born = at(0.0, 0.0, 1, 0..10);
        born.born_gamma = Some(1.25);
        let prev = vec![born, at(1.0, 0.0, 2, 10..14), at(3.0, 0.0, 3, 20..30)];
        // 1 and 2 merge (far from either centre), 3 splits in two, and one is new
        let mut new = vec![
            at(0.5, 0.5, 0, 0..14),
            at(3.0, 0.1, 0, 20..26),
            at(3.5, 0.0, 0, 26..30),
            at(9.0, 9.0, 0, 50..60),
        ];
        let mut next = 4;
        let ev = assign(&prev, &mut new, 0.01, &mut next);
        assert_eq!(
            ev,
            Events {
                births: 1,
                deaths: 0,
                mergers: 1,
                splits: 1
            }
        );
        // the merged cluster keeps the larger parent's id and its Γ at birth
        assert_eq!((new[0].id, new[0].born_gamma), (1, Some(1.25)));
        assert_eq!((new[1].id, new[2].id, new[3].id), (3, 4, 5));
        // one shared particle is not a link
        let mut again = vec![at(0.0, 0.0, 0, 13..40)];
        let ev = assign(&new[..1], &mut again, 0.01, &mut next);
        assert_eq!(ev.counts(), [1, 1, 0, 0]);
    }
}
