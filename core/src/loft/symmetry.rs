//! Symmetries of the control curves, so that tiles of one orbit come out congruent by
//! construction.
//!
//! The exact loft of a symmetric curve set is symmetric, but the engine's mesh decisions
//! (which path vertices decimation drops, which ones the face check puts back) compare
//! rounded errors with a threshold, and two images of one path can fall on either side of
//! it. Then tiles that should be one shape (one mould, one prototype) differ. Here the
//! isometries of the plane that map the periodic site set onto itself at every height are
//! found, and every decision is made the same for the whole orbit of a path (a vertex is
//! kept when any image keeps it), so tiles of one orbit get the same vertices to rounding.
//!
//! The symmetry only ever adds path vertices; the geometry of every vertex is still computed
//! from its own sites, so a symmetry found wrongly (sites that agree only within
//! [`MATCH`] of the spacing) costs vertices, never accuracy.

use glam::{DMat2, DVec2};
use rustc_hash::FxHashMap as HashMap;

use super::delaunay::{add, sub, EdgeKey, PeriodicTriangulation, VRef};
use super::Sites;

/// Relative (of the mean site spacing) distance within which an image of a site must land
/// on a site for the map to count as a symmetry.
const MATCH: f64 = 1e-9;

/// Most distinct curve knots used as check heights (evenly chosen beyond it).
const MAX_KNOT_HEIGHTS: usize = 32;

/// Lattice offsets `-R..=R` in each axis whose image under each element is tabulated.
const TABULATED: i32 = 3;

/// One symmetry `x -> linear x + shift` of the periodic site set, at every height.
struct Element {
    linear: DMat2,
    /// The translation part (the maps of vertices need only `image` and `offsets`; the tests
    /// read it).
    #[cfg_attr(not(test), allow(dead_code))]
    shift: DVec2,
    /// `image[i] = (j, d)`: the element maps site `i` onto site `j` in cell `d`.
    image: Vec<VRef>,
    /// Whether the element reverses orientation.
    mirror: bool,
    /// For lattice offsets `o` in `-TABULATED..=TABULATED`: the translation element `tau`
    /// and cells `m` with `linear L(o) = shift(tau) + L(m)`.
    offsets: Vec<(u32, [i32; 2])>,
}

/// The symmetries found (the identity first).
pub(super) struct Symmetry {
    elements: Vec<Element>,
}

/// The linear parts tried: rotations by multiples of 60 and 90 degrees and mirrors in lines
/// at multiples of 30 and 45 degrees (every point group of a wallpaper group is made of
/// these; which of them fit the torus is for the check to find).
fn candidate_linear_parts() -> Vec<(DMat2, bool)> {
    let mut out: Vec<(DMat2, bool)> = Vec::new();
    let degrees = [0.0, 60.0, 90.0, 120.0, 180.0, 240.0, 270.0, 300.0];
    for d in degrees {
        out.push((DMat2::from_angle(f64::to_radians(d)), false));
    }
    for d in [0.0, 30.0, 45.0, 60.0, 90.0, 120.0, 135.0, 150.0] {
        // Mirror in the line at angle a: rotation by 2a composed with y -> -y.
        let r = DMat2::from_angle(f64::to_radians(2.0 * d));
        out.push((r * DMat2::from_cols(DVec2::X, DVec2::NEG_Y), true));
    }
    out.iter_mut().for_each(|(m, _)| {
        // Exact zeros and ones, so that the maps of lattice vectors round the same way.
        for v in [&mut m.x_axis, &mut m.y_axis] {
            for c in [&mut v.x, &mut v.y] {
                *c = [-1.0, -0.5, 0.0, 0.5, 1.0].into_iter().find(|r| (*c - r).abs() < 1e-12).unwrap_or(*c);
            }
        }
    });
    out
}

/// Sites of one height bucketed on a grid of about one site per bucket.
struct Buckets {
    period: DVec2,
    counts: [i64; 2],
    grid: HashMap<[i64; 2], Vec<u32>>,
}

impl Buckets {
    fn new(points: &[DVec2], period: DVec2) -> Self {
        let n = points.len().max(1) as f64;
        let side = (period.x * period.y / n).sqrt();
        let counts = [period.x, period.y].map(|l| ((l / side).floor() as i64).clamp(1, 1 << 20));
        let mut b = Self { period, counts, grid: HashMap::default() };
        for (i, &p) in points.iter().enumerate() {
            b.grid.entry(b.key(p)).or_default().push(i as u32);
        }
        b
    }

    fn key(&self, p: DVec2) -> [i64; 2] {
        let f = (p / self.period).fract_gl();
        [0, 1].map(|k| ((f[k] * self.counts[k] as f64) as i64).clamp(0, self.counts[k] - 1))
    }

    /// The site within `tol` of `p` on the torus, and the cells `d` with `p = site + L(d)`.
    fn find(&self, points: &[DVec2], p: DVec2, tol: f64) -> Option<VRef> {
        let key = self.key(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                let k = [(key[0] + di).rem_euclid(self.counts[0]), (key[1] + dj).rem_euclid(self.counts[1])];
                for &i in self.grid.get(&k).into_iter().flatten() {
                    let d = (p - points[i as usize]) / self.period;
                    let cells = d.round();
                    if ((d - cells) * self.period).length() <= tol {
                        return Some(VRef { site: i, off: [cells.x as i32, cells.y as i32] });
                    }
                }
            }
        }
        None
    }
}

impl Symmetry {
    /// The isometries of the plane that map the periodic set of curves onto itself: every
    /// site onto a site, in the same cell at every check height, and the lattice onto
    /// translation symmetries. (Not always a permutation of the domain's sites: a sixth turn
    /// of a hexagonal pattern on its rectangular domain does not map the rectangle's lattice
    /// onto itself, so two sites of the domain may go to copies of one site in different
    /// cells; it still maps every tile onto a congruent tile.) The check heights are `0`,
    /// `T`, the curve knots, eight even heights, and a point inside every interval between
    /// those.
    pub(super) fn detect(sites: &Sites) -> Self {
        let n = sites.curves.len();
        if n == 0 {
            return Self { elements: Vec::new() };
        }
        let period = sites.period();
        let t = sites.domain.thickness();
        let tol = MATCH * (period.x * period.y / n.max(1) as f64).sqrt();
        let mut knots: Vec<f64> =
            sites.curves.iter().flat_map(|c| c.knots()).filter(|z| *z > 0.0 && *z < t).collect();
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        if knots.len() > MAX_KNOT_HEIGHTS {
            let step = knots.len() as f64 / MAX_KNOT_HEIGHTS as f64;
            knots = (0..MAX_KNOT_HEIGHTS).map(|k| knots[(k as f64 * step) as usize]).collect();
        }
        let mut zs: Vec<f64> = (0..=8).map(|k| t * f64::from(k) / 8.0).chain(knots).collect();
        zs.sort_by(f64::total_cmp);
        zs.dedup();
        let inner: Vec<f64> = zs.windows(2).map(|w| w[0] + 0.381_966_011_250_105 * (w[1] - w[0])).collect();
        zs.extend(inner);
        let at: Vec<Vec<DVec2>> = zs.iter().map(|&z| sites.at(z)).collect();
        let buckets = Buckets::new(&at[0], period);

        // Where `linear x + shift` takes each site, if onto a site at every height (in the
        // same cell throughout: curves are continuous).
        let check = |linear: DMat2, shift: DVec2| -> Option<Vec<VRef>> {
            let mut image = Vec::with_capacity(n);
            for i in 0..n {
                let v = buckets.find(&at[0], linear * at[0][i] + shift, tol)?;
                let cell = sites.domain.lattice(v.off[0], v.off[1]);
                for level in &at[1..] {
                    if (linear * level[i] + shift - level[v.site as usize] - cell).length() > tol {
                        return None;
                    }
                }
                image.push(v);
            }
            Some(image)
        };
        let mut found: Vec<(DMat2, DVec2, bool, Vec<VRef>)> = Vec::new();
        for (linear, mirror) in candidate_linear_parts() {
            for j in 0..n {
                let shift = at[0][j] - linear * at[0][0];
                if let Some(image) = check(linear, shift) {
                    found.push((linear, shift, mirror, image));
                }
            }
        }
        // The translations come first (the identity, site 0 onto itself, first of all).
        let translations: Vec<usize> = (0..found.len()).filter(|&k| found[k].0 == DMat2::IDENTITY).collect();
        let translation_of = |u: DVec2| -> Option<(u32, [i32; 2])> {
            translations.iter().find_map(|&k| {
                let d = (u - found[k].1) / period;
                let m = d.round();
                (((d - m) * period).length() <= tol).then_some((k as u32, [m.x as i32, m.y as i32]))
            })
        };
        let side = 2 * TABULATED + 1;
        let mut elements = Vec::with_capacity(found.len());
        for (linear, shift, mirror, image) in &found {
            // The element must map lattice translations onto translation symmetries, or
            // images of sites in other cells would not be sites.
            let offsets: Option<Vec<(u32, [i32; 2])>> = (0..side * side)
                .map(|k| {
                    let o = [k % side - TABULATED, k / side - TABULATED];
                    translation_of(*linear * sites.domain.lattice(o[0], o[1]))
                })
                .collect();
            if let Some(offsets) = offsets {
                elements.push(Element {
                    linear: *linear,
                    shift: *shift,
                    image: image.clone(),
                    mirror: *mirror,
                    offsets,
                });
            }
        }
        // Translation indices refer to `found`; elements keep all of them (the identity maps
        // the lattice onto itself, so every translation passes), so the indices agree.
        debug_assert!(translations
            .iter()
            .all(|&k| k < elements.len() && elements[k].linear == DMat2::IDENTITY));
        Self { elements }
    }

    /// Number of elements (at least 1: the identity).
    pub(super) fn len(&self) -> usize {
        self.elements.len()
    }

    /// The image of vertex `v` under element `g`.
    fn map(&self, g: usize, v: VRef) -> Option<VRef> {
        let e = &self.elements[g];
        let base = *e.image.get(v.site as usize)?;
        let r = TABULATED;
        if v.off.iter().any(|o| !(-r..=r).contains(o)) {
            return None;
        }
        let side = 2 * r + 1;
        let (tau, m) = e.offsets[((v.off[1] + r) * side + v.off[0] + r) as usize];
        // linear (c_i + L(o)) + shift = c_j + L(d) + shift(tau) + L(m) = tau(c_j) + L(d + m).
        let moved = self.elements[tau as usize].image[base.site as usize];
        Some(VRef { site: moved.site, off: add(add(moved.off, base.off), m) })
    }

    /// The triangle that element `g` maps triangle `t` of `tri` onto, if `tri` holds it
    /// (co-circular sites may be split along the other diagonal in the image).
    fn image_triangle(&self, g: usize, tri: &PeriodicTriangulation, t: u32) -> Option<u32> {
        let src = tri.triangles[t as usize];
        let mut w = [self.map(g, src[0])?, self.map(g, src[1])?, self.map(g, src[2])?];
        if self.elements[g].mirror {
            w.swap(1, 2);
        }
        let (t2, k2) = tri.edge(EdgeKey::of(w[0], w[1]))?;
        let c = tri.at_corner(t2, k2);
        let third = c[(k2 as usize + 2) % 3];
        (third.site == w[2].site && sub(third.off, c[k2 as usize].off) == sub(w[2].off, w[0].off))
            .then_some(t2)
    }

    /// For every triangle of `tri`, a label shared by its whole orbit (the smallest triangle
    /// index of the orbit, once the labels are flattened).
    pub(super) fn orbits(&self, tri: &PeriodicTriangulation) -> Vec<u32> {
        let nt = tri.triangles.len();
        let mut parent: Vec<u32> = (0..nt as u32).collect();
        fn root(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        if self.len() > 1 {
            let mut seen = vec![false; nt];
            for t in 0..nt as u32 {
                if seen[t as usize] {
                    continue;
                }
                seen[t as usize] = true;
                for g in 1..self.len() {
                    let Some(t2) = self.image_triangle(g, tri, t) else { continue };
                    seen[t2 as usize] = true;
                    let (a, b) = (root(&mut parent, t), root(&mut parent, t2));
                    if a != b {
                        let (lo, hi) = (a.min(b), a.max(b));
                        parent[hi as usize] = lo;
                    }
                }
            }
        }
        (0..nt as u32).map(|t| root(&mut parent, t)).collect()
    }

    /// The linear part and shift of element `g`.
    #[cfg(test)]
    fn affine(&self, g: usize) -> (DMat2, DVec2) {
        (self.elements[g].linear, self.elements[g].shift)
    }
}

/// Make `keep` the same over every orbit (a vertex stays when any image keeps it); returns
/// the `(slab, triangle)` entries it turned on.
pub(super) fn symmetrize(keep: &mut [Vec<bool>], orbits: &[Vec<u32>]) -> Vec<(u32, u32)> {
    let mut added = Vec::new();
    for (s, (keep, orbit)) in keep.iter_mut().zip(orbits).enumerate() {
        let mut any = vec![false; keep.len()];
        for (t, &o) in orbit.iter().enumerate() {
            any[o as usize] |= keep[t];
        }
        for (t, &o) in orbit.iter().enumerate() {
            if any[o as usize] && !keep[t] {
                keep[t] = true;
                added.push((s as u32, t as u32));
            }
        }
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::layer::{group_layer, LayerStack, Matching};
    use crate::input::wallpaper::Group;
    use crate::input::{ControlCurve, Domain, Interpolation};

    const SQRT3: f64 = 1.732_050_807_568_877_2;

    fn stack(
        group: Group,
        cell: DVec2,
        repeat: [usize; 2],
        motifs: &[&[DVec2]],
    ) -> (Domain, Vec<ControlCurve>) {
        let d = Domain::new(cell.x * repeat[0] as f64, cell.y * repeat[1] as f64, 1.0).expect("domain");
        let last = motifs.len() - 1;
        let layers = motifs
            .iter()
            .enumerate()
            .map(|(k, m)| group_layer(k as f64 / last as f64, group, m, &d, repeat).expect("layer"))
            .collect();
        let s = LayerStack { layers, matching: Matching::InOrder, interpolation: Interpolation::Linear };
        (d, s.curves(&d).expect("curves"))
    }

    fn detect(d: Domain, curves: &[ControlCurve]) -> Symmetry {
        Symmetry::detect(&Sites { curves, domain: d })
    }

    #[test]
    fn wallpaper_stacks_have_their_groups_symmetries() {
        let hex = DVec2::new(1.0, SQRT3);
        let a: &[DVec2] = &[DVec2::new(0.21, 0.33)];
        let b: &[DVec2] = &[DVec2::new(0.27, 0.41)];
        // Elements modulo the domain lattice: the order of the point group times the
        // centring times the repeated cells.
        for (group, cell, repeat, elements) in [
            (Group::P6, hex, [1, 1], 12),
            (Group::P6m, hex, [1, 1], 24),
            (Group::P3, hex, [1, 1], 6),
            (Group::P4g, DVec2::ONE, [1, 1], 8),
            (Group::P4, DVec2::ONE, [2, 1], 8),
            (Group::Pgg, DVec2::new(1.0, 1.3), [1, 1], 4),
            (Group::Cmm, DVec2::new(1.0, 1.4), [1, 2], 16),
        ] {
            let (d, curves) = stack(group, cell, repeat, &[a, b]);
            let sym = detect(d, &curves);
            assert_eq!(sym.len(), elements, "{}", group.name());
            assert_eq!(sym.affine(0), (DMat2::IDENTITY, DVec2::ZERO), "identity first");
            let mirrors = (0..sym.len()).filter(|&g| sym.elements[g].mirror).count();
            let has_mirrors = matches!(group, Group::P6m | Group::P4g | Group::Pgg | Group::Cmm);
            assert_eq!(mirrors > 0, has_mirrors, "{}: mirrors {mirrors}", group.name());
        }
    }

    #[test]
    fn every_element_maps_the_sites_onto_sites_at_every_height() {
        let (d, curves) = stack(
            Group::P6,
            DVec2::new(1.0, SQRT3),
            [1, 1],
            &[&[DVec2::new(0.21, 0.33)], &[DVec2::new(0.27, 0.41)]],
        );
        let sites = Sites { curves: &curves, domain: d };
        let sym = Symmetry::detect(&sites);
        for z in [0.0, 0.123, 0.77, 1.0] {
            let p = sites.at(z);
            for g in 0..sym.len() {
                let (linear, shift) = sym.affine(g);
                for i in 0..p.len() {
                    for o in [[0, 0], [1, 0], [0, -1], [2, 1]] {
                        let v = sym.map(g, VRef { site: i as u32, off: o }).expect("tabulated offset");
                        let image = linear * sites.pos(VRef { site: i as u32, off: o }, z) + shift;
                        assert!(
                            (image - sites.pos(v, z)).length() < 1e-12,
                            "g {g} site {i} cell {o:?} at {z}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn generic_and_perturbed_sites_have_only_the_identity() {
        let d = Domain::new(1.0, 1.0, 1.0).expect("domain");
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let curves: Vec<ControlCurve> = (0..50)
            .map(|_| {
                let p = DVec2::new(next(), next());
                ControlCurve::line(p, p + DVec2::new(next() - 0.5, next() - 0.5) * 0.1, 1.0)
            })
            .collect();
        assert_eq!(detect(d, &curves).len(), 1);
        // A p4 stack with one curve moved by 1e-6 of the spacing at the top is no longer p4.
        let (d, mut curves) =
            stack(Group::P4, DVec2::ONE, [1, 1], &[&[DVec2::new(0.2, 0.1)], &[DVec2::new(0.25, 0.1)]]);
        assert_eq!(detect(d, &curves).len(), 4);
        let p = curves[1].eval(0.0, 1.0);
        let q = curves[1].eval(1.0, 1.0) + DVec2::new(5e-7, 0.0);
        curves[1] = ControlCurve::line(p, q, 1.0);
        assert_eq!(detect(d, &curves).len(), 1, "only the identity maps the moved curve");
    }

    #[test]
    fn orbits_are_unions_of_images() {
        let hex = DVec2::new(1.0, SQRT3);
        for (group, cell, repeat) in [
            (Group::P3, hex, [1, 1]),
            (Group::P2, DVec2::new(1.0, 1.3), [2, 1]),
            (Group::P4g, DVec2::ONE, [1, 1]),
        ] {
            let (d, curves) =
                stack(group, cell, repeat, &[&[DVec2::new(0.13, 0.21)], &[DVec2::new(0.18, 0.26)]]);
            let sites = Sites { curves: &curves, domain: d };
            let sym = Symmetry::detect(&sites);
            let pts = sites.at(0.5);
            let layer = super::super::delaunay::Layer { sites: &pts, period: sites.period() };
            let spacing = (d.width() * d.height() / pts.len() as f64).sqrt();
            let tri = PeriodicTriangulation::delaunay(&layer, 0.5, 1e-9 * spacing).expect("triangulation");
            let orbits = sym.orbits(&tri);
            assert_eq!(orbits.len(), tri.triangles.len());
            let mut generic_triangles = 0;
            for t in 0..tri.triangles.len() as u32 {
                assert!(orbits[t as usize] <= t, "labels are the smallest member");
                let images: Vec<Option<u32>> =
                    (0..sym.len()).map(|g| sym.image_triangle(g, &tri, t)).collect();
                for t2 in images.iter().flatten() {
                    assert_eq!(orbits[t as usize], orbits[*t2 as usize], "{} t {t}", group.name());
                }
                // Co-circular sites (mirror-symmetric trapezoids, the squares round a quarter
                // turn's centre) are split along either diagonal; every image of a triangle
                // co-circular with none of its neighbours is a triangle.
                let generic = (0..3u8).all(|k| {
                    tri.quad(t, k).is_some_and(|(q, _)| {
                        super::super::delaunay::voronoi_edge_length(q.map(|v| layer.pos(v))).abs()
                            > 1e-6 * spacing
                    })
                });
                if generic {
                    generic_triangles += 1;
                    assert!(images.iter().all(Option::is_some), "{} t {t}: {images:?}", group.name());
                }
            }
            assert_eq!(generic_triangles > 0, group != Group::P4g, "{}", group.name());

            let mut keep = vec![vec![false; tri.triangles.len()]];
            keep[0][5] = true;
            let added = symmetrize(&mut keep, std::slice::from_ref(&orbits));
            let members = orbits.iter().filter(|&&o| o == orbits[5]).count();
            assert_eq!(added.len(), members - 1);
            assert!(keep[0].iter().zip(&orbits).all(|(&k, &o)| k == (o == orbits[5])));
        }
    }
}
