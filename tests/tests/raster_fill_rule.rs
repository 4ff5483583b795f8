//! The top-left fill rule, on exact sample centres.
//!
//! Pairs of triangles share an edge that runs exactly through sample centres (vertical,
//! horizontal, diagonal at slopes ±1 and 2): every sample on the shared edge is drawn exactly
//! once, by the triangle for which it is a top or left edge, whatever the winding or vertex
//! order. And the rule itself: a sample exactly on a top or left edge is covered, on a bottom
//! or right edge is not; moving the edge by one sub-pixel step (1/256) flips that.
//!
//! The grid is 64 × 64 samples, so every window position used (multiples of 1/256) is exact
//! in f32 clip space and in the 24.8 fixed point.

use glam::{Mat4, Vec3, Vec4};
use tessel_core::raster::{Cull, EMPTY, Viewport};
use tessel_core::shade::interp::Mode;
use tessel_tests::harness::{self, ClipDraw, Coverage, Object, coverage, window_to_clip};

const VP: Viewport = Viewport { width: 64, height: 64 };

type P = (f64, f64);

fn clip_of(pts: &[P]) -> Vec<Vec4> {
    pts.iter().map(|&(x, y)| window_to_clip(x, y, VP)).collect()
}

/// Coverage of triangles given as window-space vertex triples; triangle k gets id k.
fn cover(tris: &[[P; 3]]) -> Coverage {
    let pts: Vec<P> = tris.iter().flatten().copied().collect();
    let clip = clip_of(&pts);
    let indices: Vec<u32> = (0..pts.len() as u32).collect();
    coverage(&[ClipDraw { clip: &clip, indices: &indices, cull: Cull::None }], VP, 64)
}

/// The 6 orderings of a triangle's vertices (both windings, every rotation).
fn orderings(t: [P; 3]) -> [[P; 3]; 6] {
    let [a, b, c] = t;
    [[a, b, c], [b, c, a], [c, a, b], [a, c, b], [c, b, a], [b, a, c]]
}

struct SharedEdge {
    name: &'static str,
    /// Ends of the shared edge (sample centres).
    a: P,
    b: P,
    /// The triangle that should own the edge's samples (the edge is its top or left edge).
    owner_apex: P,
    /// The other triangle.
    other_apex: P,
    /// Samples strictly between a and b on the edge.
    samples: Vec<(u32, u32)>,
}

fn cases() -> Vec<SharedEdge> {
    vec![
        SharedEdge {
            name: "vertical x = 20.5",
            a: (20.5, 5.5),
            b: (20.5, 40.5),
            // Interior to the right of a vertical edge: a left edge.
            owner_apex: (37.75, 24.25),
            other_apex: (5.25, 20.75),
            samples: (6..=39).map(|j| (20, j)).collect(),
        },
        SharedEdge {
            name: "horizontal y = 20.5",
            a: (5.5, 20.5),
            b: (40.5, 20.5),
            // Interior below a horizontal edge: a top edge.
            owner_apex: (25.75, 37.25),
            other_apex: (22.25, 4.75),
            samples: (6..=39).map(|i| (i, 20)).collect(),
        },
        SharedEdge {
            name: "diagonal slope +1",
            a: (5.5, 5.5),
            b: (40.5, 40.5),
            // The triangle at larger x (above-right, y down) has it as a left edge.
            owner_apex: (35.25, 8.75),
            other_apex: (9.75, 37.25),
            samples: (6..=39).map(|k| (k, k)).collect(),
        },
        SharedEdge {
            name: "diagonal slope +2",
            a: (10.5, 2.5),
            b: (30.5, 42.5),
            owner_apex: (40.25, 10.75),
            other_apex: (3.75, 35.25),
            samples: (1..=19).map(|t| (10 + t, 2 + 2 * t)).collect(),
        },
        SharedEdge {
            name: "anti-diagonal slope -1",
            a: (40.5, 5.5),
            b: (5.5, 40.5),
            owner_apex: (37.75, 33.25),
            other_apex: (8.25, 9.75),
            samples: (1..=34).map(|k| (40 - k, 5 + k)).collect(),
        },
    ]
}

#[test]
fn shared_edges_through_sample_centres_are_drawn_exactly_once() {
    for case in cases() {
        let owner = [case.a, case.b, case.owner_apex];
        let other = [case.a, case.b, case.other_apex];
        let mut combos = 0;
        for (ko, o) in orderings(owner).into_iter().enumerate() {
            for (kt, t) in orderings(other).into_iter().enumerate() {
                // Submit in both orders: the owner first (id 0) or second (id 1).
                for owner_first in [true, false] {
                    let (tris, owner_id) = if owner_first { ([o, t], 0) } else { ([t, o], 1) };
                    let c = cover(&tris);
                    let doubles = c.count.iter().filter(|&&n| n > 1).count();
                    assert_eq!(doubles, 0, "{}: samples covered twice (orders {ko}, {kt})", case.name);
                    for &(i, j) in &case.samples {
                        assert_eq!(
                            c.at(i, j),
                            1,
                            "{}: sample ({i}, {j}) on the shared edge covered {} times (orders {ko}, {kt})",
                            case.name,
                            c.at(i, j)
                        );
                        assert_eq!(
                            c.id(i, j),
                            owner_id,
                            "{}: sample ({i}, {j}) on the shared edge drawn by the wrong side",
                            case.name
                        );
                    }
                    combos += 1;
                }
            }
        }
        eprintln!(
            "{}: {} edge samples, once each, by the owner, over {combos} orderings",
            case.name,
            case.samples.len()
        );
    }
}

/// The right isosceles triangle T1 with its top edge y = 10.5 and left edge x = 10.5 and the
/// complementary T2 with its bottom edge y = 30.5 and right edge x = 30.5; together the square
/// of samples 10..=29 × 10..=29.
fn t1(d: f64) -> [P; 3] {
    [(10.5 + d, 10.5 + d), (30.5 + d, 10.5 + d), (10.5 + d, 30.5 + d)]
}

fn t2(d: f64) -> [P; 3] {
    [(30.5 + d, 10.5 + d), (30.5 + d, 30.5 + d), (10.5 + d, 30.5 + d)]
}

fn covered(c: &Coverage) -> Vec<(u32, u32)> {
    let mut v = Vec::new();
    for j in 0..VP.height {
        for i in 0..VP.width {
            if c.at(i, j) > 0 {
                v.push((i, j));
            }
        }
    }
    v
}

#[test]
fn top_and_left_edges_own_their_samples_bottom_and_right_do_not() {
    for o in orderings(t1(0.0)) {
        let c = cover(&[o]);
        // Top edge y = 10.5, samples (11..=29, 10), and left edge x = 10.5, (10, 11..=29).
        for k in 11..=29 {
            assert_eq!(c.at(k, 10), 1, "top edge sample ({k}, 10) not covered");
            assert_eq!(c.at(10, k), 1, "left edge sample (10, {k}) not covered");
        }
        // The corner where top meets left is covered; where either meets the hypotenuse not.
        assert_eq!(c.at(10, 10), 1, "top-left corner");
        assert_eq!(c.at(30, 10), 0, "top-right corner is on the hypotenuse (a right edge)");
        assert_eq!(c.at(10, 30), 0, "bottom-left corner is on the hypotenuse");
        // The hypotenuse x + y = 41 (interior to its upper left) is a right edge.
        for i in 11..=29 {
            assert_eq!(c.at(i, 40 - i), 0, "hypotenuse sample ({i}, {}) of T1 covered", 40 - i);
        }
        // Samples (i, j) with i, j ≥ 10 and i + j < 40: 20·21/2.
        assert_eq!(c.total(), 210, "T1 sample count");
        assert!(covered(&c).iter().all(|&(i, j)| i >= 10 && j >= 10 && i + j < 40));
    }
    for o in orderings(t2(0.0)) {
        let c = cover(&[o]);
        for k in 11..=29 {
            assert_eq!(c.at(30, k), 0, "right edge sample (30, {k}) covered");
            assert_eq!(c.at(k, 30), 0, "bottom edge sample ({k}, 30) covered");
        }
        assert_eq!(c.at(30, 30), 0, "bottom-right corner");
        // The hypotenuse of T2 (interior to its lower right) is a left edge.
        for i in 11..=29 {
            assert_eq!(c.at(i, 40 - i), 1, "hypotenuse sample ({i}, {}) of T2 not covered", 40 - i);
        }
        assert_eq!(c.at(30, 10), 0, "T2's top corner is on its right edge");
        assert_eq!(c.at(10, 30), 0, "T2's left corner is on its bottom edge");
        // i, j ≤ 29 and i + j ≥ 40: 19·20/2.
        assert_eq!(c.total(), 190, "T2 sample count");
    }
    // Together: the 20 × 20 square of samples, once each.
    let c = cover(&[t1(0.0), t2(0.0)]);
    assert_eq!(c.total(), 400);
    assert!(covered(&c).iter().all(|&(i, j)| (10..30).contains(&i) && (10..30).contains(&j)));
    assert!(c.count.iter().all(|&n| n <= 1));
    eprintln!("T1 210 samples, T2 190, square 400: top/left owned, bottom/right not");
}

#[test]
fn one_subpixel_step_decides_edge_samples() {
    let step = 1.0 / 256.0;
    // T1 moved down-right by one step: its top and left edges leave the sample centres (now
    // outside), its hypotenuse moves past them (now inside).
    let c = cover(&[t1(step)]);
    for k in 11..=29 {
        assert_eq!(c.at(k, 10), 0, "sample ({k}, 10) above the moved top edge");
        assert_eq!(c.at(10, k), 0, "sample (10, {k}) left of the moved left edge");
        assert_eq!(c.at(k, 40 - k), 1, "sample ({k}, {}) inside the moved hypotenuse", 40 - k);
    }
    // Moved up-left by one step: top and left edge samples strictly inside, hypotenuse outside.
    let c = cover(&[t1(-step)]);
    for k in 11..=29 {
        assert_eq!(c.at(k, 10), 1);
        assert_eq!(c.at(10, k), 1);
        assert_eq!(c.at(k, 40 - k), 0);
    }
    // T2 moved down-right: its right and bottom edges pass beyond the centres (inside now).
    let c = cover(&[t2(step)]);
    for k in 11..=29 {
        assert_eq!(c.at(30, k), 1, "sample (30, {k}) inside the moved right edge");
        assert_eq!(c.at(k, 30), 1, "sample ({k}, 30) inside the moved bottom edge");
        assert_eq!(c.at(k, 40 - k), 0, "sample ({k}, {}) outside the moved hypotenuse", 40 - k);
    }
    let c = cover(&[t2(-step)]);
    for k in 11..=29 {
        assert_eq!(c.at(30, k), 0);
        assert_eq!(c.at(k, 30), 0);
        assert_eq!(c.at(k, 40 - k), 1);
    }
    eprintln!("±1/256 moves flip every edge sample as the exact edge functions say");
}

/// Equal up to f32 rounding of the barycentric weights (which sum to 1 only to ~1 ulp).
fn close(a: [f32; 4], b: [f32; 4]) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-6)
}

/// The same shared edges through the full pipeline (vertex stage, bins, tiles, visibility
/// buffer, shading): two triangles with different flat vertex colours, positions given
/// directly in clip space (view-projection identity), one sample per pixel.
#[test]
fn full_pipeline_draws_each_shared_edge_sample_once_by_its_owner() {
    let cam = harness::Camera {
        eye: glam::DVec3::new(0.0, 0.0, 1.0),
        view_proj: glam::DMat4::IDENTITY,
        inv_view_proj: glam::DMat4::IDENTITY,
        width: VP.width,
        height: VP.height,
    };
    for case in cases() {
        let red = Vec4::new(1.0, 0.0, 0.0, 1.0);
        let green = Vec4::new(0.0, 1.0, 0.0, 1.0);
        let pts = [case.a, case.b, case.owner_apex, case.b, case.a, case.other_apex];
        let positions: Vec<Vec3> = clip_of(&pts).iter().map(|c| c.truncate()).collect();
        let colors = vec![red, red, red, green, green, green];
        let mesh = harness::mesh(positions, colors, (0..6).collect());
        let p = harness::prepared(
            &cam,
            1,
            Mode::Perspective,
            vec![Object { model: Mat4::IDENTITY, ..Object::unlit(mesh) }],
        );
        let f = harness::render(&p);
        let img = harness::layer0(&f);
        for &(i, j) in &case.samples {
            let px = img.get(i, j);
            assert!(
                close(px, [1.0, 0.0, 0.0, 1.0]),
                "{}: pixel ({i}, {j}) = {px:?}, not the owner's red",
                case.name
            );
        }
        // And the coverage helper agrees on every pixel.
        let c = cover(&[[case.a, case.b, case.owner_apex], [case.b, case.a, case.other_apex]]);
        for j in 0..VP.height {
            for i in 0..VP.width {
                let px = img.get(i, j);
                let expect = match c.id(i, j) {
                    EMPTY => [0.0; 4],
                    0 => [1.0, 0.0, 0.0, 1.0],
                    _ => [0.0, 1.0, 0.0, 1.0],
                };
                assert!(close(px, expect), "{}: pixel ({i}, {j}) = {px:?}, expected {expect:?}", case.name);
            }
        }
        eprintln!(
            "{}: full pipeline matches the coverage walk on all {} pixels",
            case.name,
            VP.width * VP.height
        );
    }
}
