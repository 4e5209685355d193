//! Tracking ids across detections: each new cluster takes the id of the nearest cluster of the
//! previous detection within a reach, matched greedily from the closest pair (ties by index);
//! the others get new ids.

use super::Cluster;

/// Sets `new[k].id` from `prev`, drawing fresh ids from `next_id`.
pub fn assign(prev: &[Cluster], new: &mut [Cluster], reach: f64, next_id: &mut u64) {
    let mut pairs: Vec<(f64, usize, usize)> = vec![];
    for (a, p) in prev.iter().enumerate() {
        for (b, n) in new.iter().enumerate() {
            let d = ((p.centre.0 - n.centre.0).powi(2) + (p.centre.1 - n.centre.1).powi(2)).sqrt();
            if d < reach {
                pairs.push((d, a, b));
            }
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut used_prev = vec![false; prev.len()];
    let mut matched = vec![None; new.len()];
    for (_, a, b) in pairs {
        if !used_prev[a] && matched[b].is_none() {
            used_prev[a] = true;
            matched[b] = Some(prev[a].id);
        }
    }
    for (n, m) in new.iter_mut().zip(matched) {
        n.id = m.unwrap_or_else(|| {
            let id = *next_id;
            *next_id += 1;
            id
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, id: u64) -> Cluster {
        Cluster {
            id,
            centre: (x, y),
            ..Default::default()
        }
    }

    #[test]
    fn keeps_ids_of_nearby_clusters() {
        let prev = vec![at(0.0, 0.0, 7), at(1.0, 0.0, 9)];
        let mut new = vec![at(1.05, 0.0, 0), at(5.0, 5.0, 0), at(0.02, 0.0, 0)];
        let mut next = 10;
        assign(&prev, &mut new, 0.2, &mut next);
        assert_eq!(new.iter().map(|c| c.id).collect::<Vec<_>>(), vec![9, 10, 7]);
        assert_eq!(next, 11);
    }
}
