//! Vortex detection and vortex forces against known answers (SPEC §4–5), and the point-vortex
//! model that shows why the forces give Feynman's rule.

use he4sph::sph::state::{Kind, Particles};
use he4sph::vortex::detect::{detect, Detection, Input, Method};
use he4sph::vortex::interaction_tsuzuki2021::Interaction;
use he4sph::vortex::lattice;
use he4sph::vortex::sample::Sample;
use he4sph::vortex::{detect::Bundle, Circulation, Dynamics, VortexParams, VortexState};

const DP: f64 = 0.001;

/// Lattice sites ((i + ½) dp, (j + ½) dp) of a square of `n` cells, split by `normal`.
type Points = Vec<(f64, f64)>;

fn sites(n: u32, normal: impl Fn(f64, f64) -> bool) -> (Points, Points) {
    let (mut nrm, mut sup) = (vec![], vec![]);
    for j in 0..n {
        for i in 0..n {
            let p = ((i as f64 + 0.5) * DP, (j as f64 + 0.5) * DP);
            if normal(p.0, p.1) {
                nrm.push(p)
            } else {
                sup.push(p)
            }
        }
    }
    (nrm, sup)
}

fn in_disc(p: (f64, f64), c: (f64, f64), r: f64) -> bool {
    (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2) <= r * r
}

fn run(points: &[(f64, f64)], method: Method) -> Detection {
    detect(
        &Input {
            points,
            dp: DP,
            origin: (0.0, 0.0),
            extent: 128.0 * DP,
        },
        method,
    )
}

/// Both ways of finding the leaves give the same detection.
fn both(points: &[(f64, f64)]) -> Vec<Bundle> {
    let a = run(points, Method::Mesh);
    let b = run(points, Method::Quadtree);
    assert_eq!(a.bundles, b.bundles, "mesh and quadtree disagree");
    assert_eq!(a.deepest_leaves, b.deepest_leaves);
    a.bundles
}

const DISCS: [(f64, f64, f64); 4] = [
    (0.030, 0.030, 6.0),
    (0.090, 0.032, 5.0),
    (0.031, 0.095, 7.5),
    (0.094, 0.090, 4.0),
];

#[test]
fn k_discs_give_k_clusters_with_their_members() {
    let disc_of = |x: f64, y: f64| {
        DISCS
            .iter()
            .position(|&(cx, cy, r)| in_disc((x, y), (cx, cy), r * DP))
    };
    let (pts, _) = sites(128, |x, y| disc_of(x, y).is_some());
    let bundles = both(&pts);
    assert_eq!(bundles.len(), DISCS.len());
    for b in &bundles {
        let k = disc_of(pts[b.members[0]].0, pts[b.members[0]].1).expect("a member of a disc");
        let (cx, cy, r) = DISCS[k];
        // every member is in that disc, and most of the disc is members (only leaves of the
        // 2 dp blocks that hold a single disc particle are lost at the rim)
        assert!(b
            .members
            .iter()
            .all(|&m| disc_of(pts[m].0, pts[m].1) == Some(k)));
        let disc = pts.iter().filter(|p| disc_of(p.0, p.1) == Some(k)).count();
        assert!(
            b.members.len() as f64 >= 0.8 * disc as f64,
            "disc {k}: {} of {disc}",
            b.members.len()
        );
        // the temporary centre sits within a cell of the disc's centre
        assert!(
            (b.centre.0 - cx).abs() < DP && (b.centre.1 - cy).abs() < DP,
            "{:?} vs {:?} (r = {r} dp)",
            b.centre,
            (cx, cy)
        );
    }
}

#[test]
fn a_one_particle_bridge_is_cut_by_the_thinning() {
    let (a, b) = ((0.040, 0.060), (0.058, 0.060));
    let (pts, _) = sites(128, |x, y| {
        in_disc((x, y), a, 6.0 * DP)
            || in_disc((x, y), b, 6.0 * DP)
            || ((y - 0.0605).abs() < 0.5 * DP && x > a.0 && x < b.0)
    });
    // before thinning the two discs and the bridge are one connected set of deepest leaves
    let bundles = both(&pts);
    assert_eq!(
        bundles.len(),
        2,
        "{:?}",
        bundles.iter().map(|b| b.centre).collect::<Vec<_>>()
    );
    assert!(
        bundles[0].centre.0 < 0.049 && bundles[1].centre.0 > 0.049
            || bundles[1].centre.0 < 0.049 && bundles[0].centre.0 > 0.049
    );
}

#[test]
fn scattered_single_normal_particles_are_not_clusters() {
    // every third site: no 2 dp block holds two normal particles
    let (pts, _) = sites(128, |x, y| {
        let (i, j) = ((x / DP) as i64, (y / DP) as i64);
        i % 3 == 0 && j % 3 == 0
    });
    assert!(pts.len() > 1500);
    assert!(both(&pts).is_empty());
    // nor are pairs and lines two leaves wide
    let (pts, _) = sites(128, |x, y| {
        let (i, j) = ((x / DP) as i64, (y / DP) as i64);
        (i % 8 < 2 && j % 8 == 0) || (j == 60 && i > 10 && i < 100)
    });
    assert!(both(&pts).is_empty());
}

#[test]
fn voronoi_membership_keeps_each_member_in_its_own_region() {
    // a large disc beside a small one: the large one's rim on the small one's side lies in the
    // small one's Voronoi region, so it is clipped; every member lies in its own region
    let (big, small) = ((0.045, 0.060, 12.0), (0.0655, 0.060, 5.0));
    let (pts, _) = sites(128, |x, y| {
        in_disc((x, y), (big.0, big.1), big.2 * DP)
            || in_disc((x, y), (small.0, small.1), small.2 * DP)
    });
    let bundles = both(&pts);
    assert_eq!(bundles.len(), 2);
    let d2 = |p: (f64, f64), c: (f64, f64)| (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2);
    let mut clipped = 0;
    for (k, b) in bundles.iter().enumerate() {
        let other = &bundles[1 - k];
        for &m in &b.members {
            assert!(d2(pts[m], b.centre) <= d2(pts[m], other.centre));
        }
        if k == 0 {
            // the big disc's particles nearer the small centre are not its members
            clipped = pts
                .iter()
                .enumerate()
                .filter(|(i, p)| {
                    in_disc(**p, (big.0, big.1), big.2 * DP)
                        && d2(**p, other.centre) < d2(**p, b.centre)
                        && !b.members.contains(i)
                })
                .count();
        }
    }
    assert!(clipped > 0, "the Voronoi clip removed nothing");
    // and members on the far rim of the big disc (the grown-back layer) are there
    let far = pts
        .iter()
        .position(|p| {
            (p.0 - (big.0 - 11.5 * DP)).abs() < 0.5 * DP && (p.1 - 0.0605).abs() < 0.5 * DP
        })
        .expect("a far rim site");
    assert!(bundles[0].members.contains(&far) || bundles[1].members.contains(&far));
}

#[test]
fn mesh_and_quadtree_agree_on_random_states() {
    let mut rng = he4sph::sph::rng::SplitMix64::new(7);
    for frac in [0.17, 0.3, 0.5] {
        let pts: Vec<(f64, f64)> = (0..120 * 120)
            .filter_map(|k| {
                let (i, j) = (k % 120, k / 120);
                let jitter = (rng.next_f64() - 0.5) * 0.6 * DP;
                let p = (
                    (i as f64 + 0.5) * DP + jitter,
                    (j as f64 + 0.5) * DP - jitter,
                );
                (rng.next_f64() < frac).then_some(p)
            })
            .collect();
        both(&pts);
    }
}

/// A particle state of the discs above (normal in the discs, superfluid elsewhere) for the
/// dynamics' own quantities.
fn disc_state() -> Particles<f64> {
    let mut p = Particles::default();
    let rho = 0.145;
    for j in 0..128 {
        for i in 0..128 {
            let (x, y) = ((i as f64 + 0.5) * DP, (j as f64 + 0.5) * DP);
            let inside = DISCS
                .iter()
                .any(|&(cx, cy, r)| in_disc((x, y), (cx, cy), r * DP));
            let kind = if inside {
                Kind::Normal
            } else {
                Kind::Superfluid
            };
            p.push(kind, x, y, 0.0, 0.0, rho * DP * DP, rho);
        }
    }
    p
}

fn params(spin: f64) -> VortexParams {
    VortexParams {
        q: 1.0,
        kappa: 1e-3,
        xi_h: VortexParams::default_xi_h(1.0, 1e-3, spin),
        detect_every: 1,
        circulation: Circulation::Spin,
        magnus: true,
        interaction: true,
        interaction_capped: false,
        gate: he4sph::sph::params::Gate::Pair,
        capture: 0.0,
        mobility: 0.0,
        mobility_schedule: vec![],
        split: false,
        rest_density_normal: 0.145,
        rho_s: 0.12,
        spin,
        dp: DP,
        h: 1.2 * DP,
        origin: (0.0, 0.0),
        extent: 128.0 * DP,
        method: Method::Mesh,
        damping: None,
    }
}

#[test]
fn cluster_circulation_area_and_centre() {
    let p = disc_state();
    let vp = params(20.0);
    let d = Dynamics { params: &vp };
    let mut st = VortexState::default();
    d.detect(&p, 0, &mut st);
    assert_eq!(st.clusters.len(), 4);
    let index: Vec<u32> = (0..p.len() as u32).collect();
    let m = d.members(&st, &index);
    let samples = vec![Sample::default(); m.index.len()];
    d.forces(&p, &m, &samples, &mut st);
    for c in &st.clusters {
        let n = c.ids.len() as f64;
        assert!((c.area - n * DP * DP).abs() < 1e-12 * c.area);
        // Eq. 18: Γ = Σ 2 ω0 m/ρ
        assert!((c.gamma - 2.0 * 20.0 * n * DP * DP).abs() < 1e-12 * c.gamma);
        let disc = DISCS
            .iter()
            .find(|&&(cx, cy, r)| in_disc(c.centre, (cx, cy), r * DP))
            .expect("centre inside a disc");
        assert!((c.centre.0 - disc.0).abs() < DP && (c.centre.1 - disc.1).abs() < DP);
        // no superfluid sample: no Magnus force; the repulsion acts (Γ ≥ qκ for the larger discs)
        assert_eq!(c.magnus, (0.0, 0.0));
    }
    let vortices = st.vortex_count(1e-3);
    let expect = st.clusters.iter().filter(|c| c.gamma >= 1e-3).count();
    assert_eq!(vortices, expect);
    assert!(vortices >= 1);
    // the repulsion conserves momentum
    let (sx, sy) = st.clusters.iter().fold((0.0, 0.0), |a, c| {
        (a.0 + c.interaction.0, a.1 + c.interaction.1)
    });
    let scale = st
        .clusters
        .iter()
        .map(|c| c.interaction.0.abs())
        .fold(0.0, f64::max);
    assert!(sx.abs() < 1e-12 * scale && sy.abs() < 1e-12 * scale);
    // ids stay when the same state is detected again
    let ids: Vec<u64> = st.clusters.iter().map(|c| c.id).collect();
    d.detect(&p, 1, &mut st);
    assert_eq!(ids, st.clusters.iter().map(|c| c.id).collect::<Vec<_>>());
}

/// The library's overdamped relaxation, run long (20 000 steps).
fn relax(x: &mut [(f64, f64)], inter: &Interaction, consts: (f64, f64, f64), b: f64) {
    he4sph::vortex::equilibrium::relax(x, inter, consts, b, 20000);
}

/// N point vortices of Γ = κ under the Magnus force of a rigidly rotating superfluid and their
/// repulsion, overdamped, relax to a triangular lattice at Feynman's density (SPEC §4).
#[test]
fn point_vortices_relax_to_a_feynman_lattice() {
    let (kappa, omega, rho_s) = (1e-3, 5.0, 0.12);
    let n = 200;
    let feynman = 2.0 * omega / kappa;
    let inter = Interaction {
        rho_s,
        q_kappa: kappa,
        xi_h: 0.0,
        min_gap: 1e-6,
        capped: false,
        gate: he4sph::sph::params::Gate::Pair,
    };
    let mut rng = he4sph::sph::rng::SplitMix64::new(11);
    let r0 = 1.3 * (n as f64 / (std::f64::consts::PI * feynman)).sqrt();
    let mut x: Vec<(f64, f64)> = (0..n)
        .map(|_| {
            let (a, b) = (rng.next_f64(), rng.next_f64());
            let (r, t) = (r0 * a.sqrt(), 2.0 * std::f64::consts::PI * b);
            (r * t.cos(), r * t.sin())
        })
        .collect();
    let b = lattice::triangular_spacing(omega, kappa);
    relax(&mut x, &inter, (kappa, omega, rho_s), b);
    let mut r: Vec<f64> = x.iter().map(|p| p.0.hypot(p.1)).collect();
    r.sort_by(f64::total_cmp);
    let rh = r[n / 2 - 1];
    let density = (n / 2) as f64 / (std::f64::consts::PI * rh * rh);
    // the order of the central half (a finite lattice turns into rings at its edge)
    let l = lattice::measure_within(&x, (0.0, 0.0), rh);
    eprintln!("central density {:.4} × 2Ω/κ, {l:?}", density / feynman);
    assert!(
        (density / feynman - 1.0).abs() < 0.10,
        "central density {density:.1} against 2Ω/κ = {feynman}"
    );
    assert!(l.psi6 >= 0.8, "{l:?}");
    assert!(
        (l.spacing / b - 1.0).abs() < 0.1,
        "spacing {} against {b}",
        l.spacing
    );
}

/// The small vortex scene's numbers for point vortices (κ = 0.01 cm²/s, Ω = 5 rad/s, N = 31 ≈ its
/// Feynman count in a disc of R = 0.1 cm), relaxed as above with the scene's ξh: they fill a disc
/// of the vessel's radius at Feynman's density, and their order, measured as the runs measure it
/// (ψ6 over the points off the hull), is the reference for the scene's ψ6 beside the random one.
#[test]
fn a_feynman_count_of_point_vortices_fills_the_small_vessel() {
    let (kappa, omega, rho_s, radius) = (1e-2, 5.0, 0.12, 0.1);
    let feynman = 2.0 * omega / kappa;
    let n = (feynman * std::f64::consts::PI * radius * radius).round() as usize;
    let inter = Interaction {
        rho_s,
        q_kappa: kappa,
        xi_h: 0.0051,
        min_gap: 1e-6,
        capped: true,
        gate: he4sph::sph::params::Gate::Pair,
    };
    let b = lattice::triangular_spacing(omega, kappa);
    let mut outer = vec![];
    let mut psi = vec![];
    for seed in [11, 12, 13] {
        let mut rng = he4sph::sph::rng::SplitMix64::new(seed);
        let mut x: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                let (a, c) = (rng.next_f64(), rng.next_f64());
                let (r, t) = (0.8 * radius * a.sqrt(), 2.0 * std::f64::consts::PI * c);
                (r * t.cos(), r * t.sin())
            })
            .collect();
        relax(&mut x, &inter, (kappa, omega, rho_s), b);
        let rmax = x.iter().map(|p| p.0.hypot(p.1)).fold(0.0, f64::max);
        let l = lattice::measure(&x);
        eprintln!(
            "N = {n}, seed {seed}: outermost at {:.4} cm (R = {radius}), {l:?}",
            rmax
        );
        outer.push(rmax);
        psi.push(l.psi6);
    }
    let random = lattice::random_reference(n, radius, 1).psi6;
    eprintln!("psi6 of the relaxed sets {psi:?}, of random points {random:.3}");
    // the outer ring of a Feynman-density disc of N_F vortices sits just inside the vessel's
    // radius (half a spacing in, for a lattice whose cells fill the disc)
    for r in &outer {
        assert!(
            (r / radius - 0.9).abs() < 0.1,
            "outermost {r} against R = {radius}"
        );
    }
    // in equilibrium the centres are more ordered than random points
    assert!(
        psi.iter().all(|&p| p > random),
        "{psi:?} against random {random}"
    );
}

/// The Voronoi regions on the dp mesh equal a brute-force nearest-site search, also with a few
/// sites far from most of the mesh (the case that once made the ring search crawl).
#[test]
fn voronoi_regions_match_brute_force() {
    use he4sph::vortex::detect::voronoi;
    let pts: Vec<(f64, f64)> = vec![];
    let input = Input {
        points: &pts,
        dp: DP,
        origin: (0.0, 0.0),
        extent: 300.0 * DP,
    };
    let mut rng = he4sph::sph::rng::SplitMix64::new(5);
    for n in [1usize, 2, 3, 17, 200] {
        let sites: Vec<(f64, f64)> = (0..n)
            .map(|_| (0.02 + 0.03 * rng.next_f64(), 0.25 * rng.next_f64()))
            .collect();
        let t0 = std::time::Instant::now();
        let (side, owner) = voronoi(&input, &sites);
        assert!(
            t0.elapsed().as_secs_f64() < 5.0,
            "{n} sites took {:?}",
            t0.elapsed()
        );
        assert_eq!(side, 512);
        for cy in (0..side).step_by(7) {
            for cx in (0..side).step_by(5) {
                let c = ((cx as f64 + 0.5) * DP, (cy as f64 + 0.5) * DP);
                let d = |s: (f64, f64)| (s.0 - c.0).powi(2) + (s.1 - c.1).powi(2);
                let got = owner[(cy * side + cx) as usize] as usize;
                let best = (0..n).map(|k| d(sites[k])).fold(f64::MAX, f64::min);
                assert!(
                    d(sites[got]) <= best * (1.0 + 1e-12),
                    "cell ({cx}, {cy}) with {n} sites"
                );
            }
        }
    }
}

/// `vortex.capture`: loose normal particles (held by no cluster) within the capture radius of a
/// vortex's centre join it at the next detection; a cluster without a Γ yet (just born) and a
/// loose particle beyond the radius are left alone; with capture off the membership is the
/// paper's.
#[test]
fn capture_takes_loose_normal_particles_next_to_a_vortex() {
    let mut p = disc_state();
    // three isolated normal particles: two 9 dp from disc 0's centre, one far from every disc
    let loose_at = [
        (0.030 + 9.0 * DP, 0.030),
        (0.030, 0.030 - 9.0 * DP),
        (0.060, 0.060),
    ];
    let mut loose = vec![];
    for &(x, y) in &loose_at {
        let i = (0..p.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (p.x[k] - x).powi(2) + (p.y[k] - y).powi(2);
                d(a).total_cmp(&d(b))
            })
            .expect("a particle");
        p.kind[i] = Kind::Normal;
        loose.push(p.id[i]);
    }
    let index: Vec<u32> = (0..p.len() as u32).collect();
    let step = |vp: &VortexParams, st: &mut VortexState, n: u64| {
        let d = Dynamics { params: vp };
        d.detect(&p, n, st);
        let m = d.members(st, &index);
        let samples = vec![Sample::default(); m.index.len()];
        d.forces(&p, &m, &samples, st);
    };
    let holder = |st: &VortexState, id: u32| st.clusters.iter().position(|c| c.ids.contains(&id));
    let off = params(20.0);
    let on = VortexParams {
        capture: 4.0 * off.xi_h,
        ..off.clone()
    };
    assert!(9.0 * DP < on.capture && on.capture < 20.0 * DP);
    let mut st = VortexState::default();
    step(&on, &mut st, 0);
    // just born: nothing captured
    assert!(loose.iter().all(|&id| holder(&st, id).is_none()));
    let disc0 = st
        .clusters
        .iter()
        .position(|c| (c.centre.0 - 0.030).abs() < DP && (c.centre.1 - 0.030).abs() < DP)
        .expect("disc 0's cluster");
    assert!(st.clusters[disc0].gamma >= on.q_kappa());
    let (n0, m0) = (st.clusters[disc0].ids.len(), st.clusters[disc0].mass);
    let mut plain = st.clone();
    step(&on, &mut st, 1);
    assert_eq!(holder(&st, loose[0]), Some(disc0));
    assert_eq!(holder(&st, loose[1]), Some(disc0));
    assert_eq!(holder(&st, loose[2]), None, "beyond the radius");
    let c = &st.clusters[disc0];
    assert_eq!(c.ids.len(), n0 + 2);
    assert!(c.ids.windows(2).all(|w| w[0] < w[1]));
    assert!((c.mass - m0 - 2.0 * p.mass[0]).abs() < 1e-12 * c.mass);
    // Γ counts the captured members (Eq. 18 over the members' area)
    assert!((c.gamma - 2.0 * 20.0 * (n0 + 2) as f64 * DP * DP).abs() < 1e-12 * c.gamma);
    // capture off: the paper's membership
    step(&off, &mut plain, 1);
    assert!(loose.iter().all(|&id| holder(&plain, id).is_none()));
    assert_eq!(plain.clusters[disc0].ids.len(), n0);
}

/// `vortex.gate = "vortices"`: a cluster below qκ feels no Magnus force and no repulsion; the
/// paper's gate gives it both (with a superfluid around it, Magnus needs V).
#[test]
fn the_vortices_gate_leaves_sub_quantum_clusters_as_plain_normal_fluid() {
    let mut p = disc_state();
    // a rigidly rotating superfluid about (0.064, 0.064), so that V ≠ 0 around every cluster
    for i in 0..p.len() {
        let (x, y) = (p.x[i] - 0.064, p.y[i] - 0.064);
        p.vx[i] = -5.0 * y;
        p.vy[i] = 5.0 * x;
    }
    let index: Vec<u32> = (0..p.len() as u32).collect();
    let run = |vp: &VortexParams| {
        let d = Dynamics { params: vp };
        let mut st = VortexState::default();
        d.detect(&p, 0, &mut st);
        let m = d.members(&st, &index);
        let samples: Vec<Sample> = m
            .index
            .iter()
            .map(|&i| Sample {
                svx: p.vx[i],
                svy: p.vy[i],
                count: 1,
                curl: 0.0,
            })
            .collect();
        d.forces(&p, &m, &samples, &mut st);
        st
    };
    // spin 8: the smallest disc (≈ 50 particles, Γ ≈ 0.8e-3) is below qκ, the others above
    let paper = run(&params(8.0));
    let vortices_only = run(&VortexParams {
        gate: he4sph::sph::params::Gate::Vortices,
        ..params(8.0)
    });
    let q = paper.clusters.iter().filter(|c| !c.is_vortex(1e-3)).count();
    assert!(
        q >= 1 && q < paper.clusters.len(),
        "{q} sub-quantum clusters"
    );
    for (a, b) in paper.clusters.iter().zip(&vortices_only.clusters) {
        if a.is_vortex(1e-3) {
            assert_ne!(b.magnus, (0.0, 0.0));
            assert_eq!(a.magnus, b.magnus);
        } else {
            assert_ne!(a.magnus, (0.0, 0.0));
            assert_ne!(
                a.interaction,
                (0.0, 0.0),
                "a vortex repels it in the paper's gate"
            );
            assert_eq!(b.magnus, (0.0, 0.0));
            assert_eq!(b.interaction, (0.0, 0.0));
        }
    }
}

/// `vortex.mobility`: a vortex drifts at μ (F_Magnus + F_interaction) / (ρs qκ), along the
/// vortex forces (the drag is not a force that moves it), and a cluster below qκ does not drift.
#[test]
fn mobility_drifts_vortices_along_their_forces() {
    let mut vp = params(20.0);
    let vortex = he4sph::vortex::Cluster {
        gamma: 1.3e-3,
        mass: 1e-6,
        magnus: (-2.0e-5, 1.0e-5),
        interaction: (0.5e-5, 0.25e-5),
        damping: (7.0, 7.0),
        ..Default::default()
    };
    assert_eq!(
        vortex.drift(&vp, 0.0),
        (0.0, 0.0),
        "μ = 0 is the paper's model"
    );
    vp.mobility = 0.5;
    let (ux, uy) = vortex.drift(&vp, 0.0);
    let s = 0.5 / (vp.rho_s * vp.q * vp.kappa);
    assert!(
        (ux - s * -1.5e-5).abs() < 1e-15 && (uy - s * 1.25e-5).abs() < 1e-15,
        "{ux} {uy}"
    );
    let small = he4sph::vortex::Cluster {
        gamma: 0.9e-3,
        ..vortex.clone()
    };
    assert_eq!(small.drift(&vp, 0.0), (0.0, 0.0), "below qκ: no drift");
    vp.rho_s = 0.0;
    assert_eq!(
        vortex.drift(&vp, 0.0),
        (0.0, 0.0),
        "no superfluid: no drift"
    );
}

/// `vortex.mobility_schedule`: μ is the schedule's at the evaluation's time, linear between its
/// points and held beyond them; the drift follows it, and the constant μ is ignored beside it.
#[test]
fn mobility_schedule_sets_the_drift_at_each_time() {
    let mut vp = params(20.0);
    vp.mobility = 7.0;
    vp.mobility_schedule = vec![(1.0, 0.0), (2.0, 1.0), (4.0, 1.0), (5.0, 0.0)];
    for (t, want) in [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.25, 0.25),
        (2.0, 1.0),
        (3.0, 1.0),
        (4.5, 0.5),
        (5.0, 0.0),
        (9.0, 0.0),
    ] {
        let got = vp.mobility_at(t);
        assert!((got - want).abs() < 1e-15, "t = {t}: {got} against {want}");
    }
    assert!(vp.mobile());
    let vortex = he4sph::vortex::Cluster {
        gamma: 1.3e-3,
        mass: 1e-6,
        magnus: (-2.0e-5, 1.0e-5),
        ..Default::default()
    };
    let full = vortex.drift(&vp, 3.0);
    let half = vortex.drift(&vp, 4.5);
    assert!(full.0 != 0.0 && (half.0 - 0.5 * full.0).abs() < 1e-15 * full.0.abs());
    assert_eq!(vortex.drift(&vp, 0.5), (0.0, 0.0), "before the spell");
    assert_eq!(vortex.drift(&vp, 6.0), (0.0, 0.0), "after it");
    vp.mobility_schedule = vec![(0.0, 0.0)];
    vp.mobility = 0.0;
    assert!(!vp.mobile(), "a schedule of zeros moves nothing");
}

/// `vortex.split`: a disc of normal fluid that holds 2.5 quanta by its area becomes two
/// clusters of about half each, side by side, that hold every member once; a disc of 1.9
/// quanta stays one; without the key nothing splits.
#[test]
fn split_divides_a_cluster_of_several_quanta() {
    let disc = |r: f64| {
        let mut p = Particles::<f64>::default();
        let rho = 0.145;
        for j in 0..128 {
            for i in 0..128 {
                let (x, y) = ((i as f64 + 0.5) * DP, (j as f64 + 0.5) * DP);
                let kind = if in_disc((x, y), (0.064, 0.064), r * DP) {
                    Kind::Normal
                } else {
                    Kind::Superfluid
                };
                p.push(kind, x, y, 0.0, 0.0, rho * DP * DP, rho);
            }
        }
        p
    };
    let p = disc(9.0);
    let n = p.kind.iter().filter(|k| **k == Kind::Normal).count() as f64;
    // the spin that makes the disc 2.5 quanta: 2 ω0 n dp² = 2.5 qκ
    let spin = 2.5 * 1e-3 / (2.0 * n * DP * DP);
    let detect_with = |split: bool, p: &Particles<f64>, spin: f64| {
        let vp = VortexParams {
            split,
            ..params(spin)
        };
        let mut st = VortexState::default();
        Dynamics { params: &vp }.detect(p, 0, &mut st);
        st
    };
    let whole = detect_with(false, &p, spin);
    assert_eq!(whole.clusters.len(), 1);
    let parts = detect_with(true, &p, spin);
    assert_eq!(parts.clusters.len(), 2, "{:?}", parts.clusters.len());
    let mut all: Vec<u32> = parts
        .clusters
        .iter()
        .flat_map(|c| c.ids.iter().copied())
        .collect();
    all.sort_unstable();
    assert_eq!(all, whole.clusters[0].ids, "every member once");
    let (a, b) = (&parts.clusters[0], &parts.clusters[1]);
    let (na, nb) = (a.ids.len() as f64, b.ids.len() as f64);
    assert!((na - nb).abs() <= 0.1 * (na + nb), "{na} and {nb} members");
    let gap = (a.centre.0 - b.centre.0).hypot(a.centre.1 - b.centre.1);
    // two half discs of radius R: centres 2 · 4R/(3π) ≈ 0.85 R apart
    assert!((gap / (9.0 * DP) - 0.85).abs() < 0.1, "centres {gap} apart");
    assert!(a.ids.windows(2).all(|w| w[0] < w[1]));
    assert_ne!(a.id, b.id, "each part has its own tracking id");
    // 1.9 quanta: one cluster
    let one = detect_with(true, &p, spin * 1.9 / 2.5);
    assert_eq!(one.clusters.len(), 1);
    // 3.2 quanta: three
    let three = detect_with(true, &p, spin * 3.2 / 2.5);
    assert_eq!(three.clusters.len(), 3);
}
