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

use super::delaunay::{sub, EdgeKey, PeriodicTriangulation, VRef};
use super::Sites;
use crate::geom::{nearest_image, PeriodicIndex};

/// Relative (of the mean site spacing) distance within which an image of a site must land
/// on a site for the map to count as a symmetry.
const MATCH: f64 = 1e-9;

/// Most distinct curve knots used as check heights (evenly chosen beyond it).
const MAX_KNOT_HEIGHTS: usize = 32;

/// One symmetry `x -> linear x + shift` of the periodic site set, at every height.
struct Element {
    linear: DMat2,
    shift: DVec2,
    /// Whether the element reverses orientation.
    mirror: bool,
}

/// A generating set of the symmetries found: generators of the translations (modulo the
/// domain lattice) and one element for each other linear part. Orbits are the connected
/// components of the generators' images, so the work and memory grow with the number of
/// generators (a handful), not with the order of the group (thousands of translations for a
/// large periodic pattern in one domain).
pub(super) struct Symmetry {
    generators: Vec<Element>,
    /// How many elements the generated group has, modulo the domain lattice.
    order: usize,
    /// The sites at `z = 0`, bucketed: vertices are mapped by looking up their image there.
    at0: Vec<DVec2>,
    buckets: PeriodicIndex,
    period: DVec2,
    tol: f64,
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

impl Symmetry {
    /// The isometries of the plane that map the periodic set of curves onto itself: every
    /// site onto a site, in the same cell at every check height, and the lattice onto
    /// translation symmetries. (Not always a permutation of the domain's sites: a sixth turn
    /// of a hexagonal pattern on its rectangular domain does not map the rectangle's lattice
    /// onto itself, so two sites of the domain may go to copies of one site in different
    /// cells; it still maps every tile onto a congruent tile.) The check heights are `0`,
    /// `T`, the curve knots, eight even heights, and a point inside every interval between
    /// those.
    ///
    /// Only generators are verified: a translation is tried only when the group found so far
    /// does not already take site 0 to its site, and each other linear part only until one
    /// element with it is found (the rest are that element and the translations).
    pub(super) fn detect(sites: &Sites) -> Self {
        let n = sites.curves.len();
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
        let buckets = PeriodicIndex::new(&at[0], period);
        let mut symmetry =
            Symmetry { generators: Vec::new(), order: 1, at0: at[0].clone(), buckets, period, tol };
        if n == 0 {
            return symmetry;
        }

        // Where `linear x + shift` takes each site, if onto a site at every height (in the
        // same cell throughout: curves are continuous). The site that failed the last check
        // is tried first: on a nearly symmetric input (a lattice with one curve moved) every
        // candidate fails there, so the search stays linear in the sites.
        let last_failed = std::cell::Cell::new(0usize);
        let check = |symmetry: &Symmetry, linear: DMat2, shift: DVec2| -> Option<Vec<u32>> {
            let first = last_failed.get();
            let mut image = vec![0u32; n];
            for i in std::iter::once(first).chain((0..n).filter(|&i| i != first)) {
                let maps = symmetry.find(linear * at[0][i] + shift).filter(|v| {
                    let cell = sites.domain.lattice(v.off[0], v.off[1]);
                    at[1..].iter().all(|level| {
                        (linear * level[i] + shift - level[v.site as usize] - cell).length() <= tol
                    })
                });
                let Some(v) = maps else {
                    last_failed.set(i);
                    return None;
                };
                image[i] = v.site;
            }
            Some(image)
        };
        // Translations, shortest first: `reached[j]` when the translations found take site 0
        // to site j (then the translation to j is one of them).
        let mut order: Vec<usize> = (1..n).collect();
        let length = |j: usize| nearest_image(at[0][j] - at[0][0], period).length_squared();
        order.sort_by(|&a, &b| length(a).total_cmp(&length(b)).then(a.cmp(&b)));
        let mut reached = vec![false; n];
        reached[0] = true;
        let mut permutations: Vec<Vec<u32>> = Vec::new();
        for j in order {
            if reached[j] {
                continue;
            }
            let shift = at[0][j] - at[0][0];
            let Some(image) = check(&symmetry, DMat2::IDENTITY, shift) else { continue };
            symmetry.generators.push(Element { linear: DMat2::IDENTITY, shift, mirror: false });
            permutations.push(image);
            // The orbit of site 0 under the translations so far.
            let mut stack = vec![0u32];
            reached.iter_mut().for_each(|r| *r = false);
            reached[0] = true;
            while let Some(i) = stack.pop() {
                for p in &permutations {
                    let k = p[i as usize];
                    if !std::mem::replace(&mut reached[k as usize], true) {
                        stack.push(k);
                    }
                }
            }
        }
        let translations = reached.iter().filter(|&&r| r).count();
        // Whether the translation by `u` is one of them (`u` takes site 0 onto a reached site,
        // and then it is the translation to that site).
        let is_translation = |symmetry: &Symmetry, u: DVec2| -> bool {
            symmetry.find(at[0][0] + u).is_some_and(|v| reached[v.site as usize])
        };
        let mut cosets = 1;
        for (linear, mirror) in candidate_linear_parts().into_iter().skip(1) {
            // Images of lattice vectors must be translation symmetries.
            let lattice_ok = [(1, 0), (0, 1)]
                .into_iter()
                .all(|(a, b)| is_translation(&symmetry, linear * sites.domain.lattice(a, b)));
            if !lattice_ok {
                continue;
            }
            let found = (0..n).find_map(|j| {
                let shift = at[0][j] - linear * at[0][0];
                check(&symmetry, linear, shift).map(|_| shift)
            });
            if let Some(shift) = found {
                symmetry.generators.push(Element { linear, shift, mirror });
                cosets += 1;
            }
        }
        symmetry.order = translations * cosets;
        symmetry
    }

    /// The site (and cell) at position `p` at `z = 0`, within the match tolerance.
    fn find(&self, p: DVec2) -> Option<VRef> {
        self.buckets.find(&self.at0, p, self.tol).map(|(site, off)| VRef { site, off })
    }

    /// Number of symmetries (modulo the domain lattice; 1: only the identity).
    pub(super) fn order(&self) -> usize {
        self.order
    }

    /// The image of vertex `v` under generator `g`: looked up where the map puts it at
    /// `z = 0` (the map was checked at every height, so the vertex is the same everywhere).
    fn map(&self, g: usize, v: VRef) -> Option<VRef> {
        let e = &self.generators[g];
        let p = self.at0.get(v.site as usize)?
            + self.period * DVec2::new(f64::from(v.off[0]), f64::from(v.off[1]));
        self.find(e.linear * p + e.shift)
    }

    /// The triangle that generator `g` maps triangle `t` of `tri` onto, if `tri` holds it
    /// (co-circular sites may be split along the other diagonal in the image).
    fn image_triangle(&self, g: usize, tri: &PeriodicTriangulation, t: u32) -> Option<u32> {
        let src = tri.triangles[t as usize];
        let mut w = [self.map(g, src[0])?, self.map(g, src[1])?, self.map(g, src[2])?];
        if self.generators[g].mirror {
            w.swap(1, 2);
        }
        let (t2, k2) = tri.edge(EdgeKey::of(w[0], w[1]))?;
        let c = tri.at_corner(t2, k2);
        let third = c[(k2 as usize + 2) % 3];
        (third.site == w[2].site && sub(third.off, c[k2 as usize].off) == sub(w[2].off, w[0].off))
            .then_some(t2)
    }

    /// For every triangle of `tri`, a label shared by its whole orbit: the smallest triangle
    /// index of the connected component of the generators' images.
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
        for t in 0..nt as u32 {
            for g in 0..self.generators.len() {
                let Some(t2) = self.image_triangle(g, tri, t) else { continue };
                let (a, b) = (root(&mut parent, t), root(&mut parent, t2));
                if a != b {
                    let (lo, hi) = (a.min(b), a.max(b));
                    parent[hi as usize] = lo;
                }
            }
        }
        (0..nt as u32).map(|t| root(&mut parent, t)).collect()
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
            assert_eq!(sym.order(), elements, "{}", group.name());
            assert!(sym.generators.len() <= 16, "{}: {} generators", group.name(), sym.generators.len());
            let mirrors = sym.generators.iter().filter(|g| g.mirror).count();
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
            assert!(!sym.generators.is_empty());
            for g in 0..sym.generators.len() {
                let (linear, shift) = (sym.generators[g].linear, sym.generators[g].shift);
                for i in 0..p.len() {
                    for o in [[0, 0], [1, 0], [0, -1], [2, 1]] {
                        let v = sym.map(g, VRef { site: i as u32, off: o }).expect("a site");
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
        assert_eq!(detect(d, &curves).order(), 1);
        // A p4 stack with one curve moved by 1e-6 of the spacing at the top is no longer p4.
        let (d, mut curves) =
            stack(Group::P4, DVec2::ONE, [1, 1], &[&[DVec2::new(0.2, 0.1)], &[DVec2::new(0.25, 0.1)]]);
        assert_eq!(detect(d, &curves).order(), 4);
        let p = curves[1].eval(0.0, 1.0);
        let q = curves[1].eval(1.0, 1.0) + DVec2::new(5e-7, 0.0);
        curves[1] = ControlCurve::line(p, q, 1.0);
        assert_eq!(detect(d, &curves).order(), 1, "only the identity maps the moved curve");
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
                    (0..sym.generators.len()).map(|g| sym.image_triangle(g, &tri, t)).collect();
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

#[cfg(test)]
mod large {
    use super::*;
    use crate::input::{ControlCurve, Domain};

    #[test]
    fn a_large_lattice_needs_few_generators() {
        // 64 x 64 translates of one moving site (and its mirror image in every other row):
        // thousands of symmetries, found through a handful of generators.
        let (nx, ny) = (64usize, 64usize);
        let d = Domain::new(nx as f64, ny as f64 * 0.866, 1.0).expect("domain");
        let curves: Vec<ControlCurve> = (0..nx * ny)
            .map(|k| {
                let (i, j) = ((k % nx) as f64, (k / nx) as f64);
                let p = DVec2::new(i + if j as usize % 2 == 1 { 0.5 } else { 0.0 }, j * 0.866);
                let step = if j as usize % 2 == 0 { 0.5 } else { -0.5 };
                ControlCurve::line(p, p + DVec2::new(step, 0.0), 1.0)
            })
            .collect();
        let sym = Symmetry::detect(&Sites { curves: &curves, domain: d });
        assert!(sym.order() >= nx * ny, "order {}", sym.order());
        assert!(sym.generators.len() <= 8, "{} generators", sym.generators.len());
    }
}
