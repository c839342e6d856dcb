//! Triangle-mesh wall: topology flags for edge/vertex contacts and body-frame cell grids of
//! triangles for candidate lookup (one per sphere size class: a sphere tests the cell of the
//! finest grid built for its radius).
//!
//! Face/edge/vertex contacts without double counting: an edge between two coplanar triangles,
//! or a concave edge seen from the sphere's side, never gives a contact (the faces do); a
//! vertex gives one only where one of its edges could. Coincident closest points from several
//! triangles (a sphere right above a shared edge or vertex) are merged into one contact. A
//! sphere on a finely triangulated flat mesh therefore feels exactly the plane's force.

use crate::geometry::{Feature, TriMesh, closest_point_on_triangle};
use crate::math::Vec3;
use std::collections::HashMap;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeKind {
    Boundary,
    Flat,
    /// Convex seen from the side the triangle normals point to.
    Convex,
    Concave,
}

/// One contact candidate of a sphere with a mesh, in the wall's body frame.
#[derive(Clone, Copy, Debug)]
pub struct MeshHit {
    pub triangle: u32,
    pub point: Vec3,
}

/// Contact normals closer than this (cos 20°) on one mesh are one contact (see
/// `MeshWall::keep_real_contacts`).
const MERGE_COS: f64 = 0.939_692_620_785_908_4;

#[derive(Clone, Debug)]
pub struct MeshWall {
    pub mesh: TriMesh,
    normals: Vec<Vec3>,
    /// Bounding sphere of each triangle (centre, radius): a cheap rejection before the
    /// closest-point computation.
    bounds: Vec<(Vec3, f64)>,
    edge_kind: Vec<[EdgeKind; 3]>,
    /// Triangle grids for radii up to their `reach`, finest first; the last is sized for the
    /// `reach` given to [`MeshWall::new`].
    grids: Vec<TriangleGrid>,
    /// Largest distance of a vertex from the body origin, m.
    body_radius: f64,
}

impl MeshWall {
    /// `reach`: the sphere radius the triangle grid is sized for (typically the largest of the
    /// common spheres); larger spheres still get every contact, by gathering more cells.
    pub fn new(mesh: TriMesh, reach: f64) -> MeshWall {
        let normals: Vec<Vec3> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
        let edge_kind = classify_edges(&mesh, &normals);
        let grids = TriangleGrid::levels(&mesh, reach);
        let bounds = (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = mesh.corners(t);
                let centre = (a + b + c) / 3.0;
                (centre, (a - centre).norm().max((b - centre).norm()).max((c - centre).norm()))
            })
            .collect();
        let body_radius = mesh.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
        MeshWall { mesh, normals, bounds, edge_kind, grids, body_radius }
    }

    pub fn reach(&self) -> f64 {
        self.coarsest().reach
    }

    fn coarsest(&self) -> &TriangleGrid {
        self.grids.last().expect("at least one grid")
    }

    /// The finest grid built for spheres of radius r; None when r exceeds every grid's reach.
    fn grid_for(&self, r: f64) -> Option<&TriangleGrid> {
        self.grids.iter().find(|g| r <= g.reach)
    }

    /// Largest distance of a vertex from the body origin, m (bounds how far the surface moves
    /// when the wall turns).
    pub fn body_radius(&self) -> f64 {
        self.body_radius
    }

    fn edge_active(kind: EdgeKind, positive_side: bool) -> bool {
        match kind {
            EdgeKind::Boundary => true,
            EdgeKind::Flat => false,
            EdgeKind::Convex => positive_side,
            EdgeKind::Concave => !positive_side,
        }
    }

    /// Contacts of a sphere (centre `p` in body frame, radius `r`) with the mesh, appended to
    /// `out` in triangle order, one per distinct closest point.
    pub fn contacts(&self, p: &Vec3, r: f64, out: &mut Vec<MeshHit>) {
        if let Some(grid) = self.grid_for(r) {
            self.contacts_among(grid.candidates(p), p, r, out);
        } else {
            // A sphere larger than the grids were built for: gather the cells it can reach.
            let list = self.coarsest().candidates_within(p, r);
            self.contacts_among(&list, p, r, out);
        }
    }

    /// Whether any triangle comes within `r` of `p` — a superset of [`Self::contacts`] being
    /// non-empty (no edge-activity or duplicate rules), for the walls' candidate lists, which
    /// may hold more than the contacts. Stops at the first such triangle.
    pub fn within(&self, p: &Vec3, r: f64) -> bool {
        let near = |t: u32| {
            let (centre, radius) = self.bounds[t as usize];
            let reach = radius + r;
            if (p - centre).norm_squared() >= reach * reach {
                return false;
            }
            let [a, b, c] = self.mesh.corners(t as usize);
            if (p - a).dot(&self.normals[t as usize]).abs() >= r {
                return false;
            }
            let (q, _) = closest_point_on_triangle(p, &a, &b, &c);
            (p - q).norm_squared() < r * r
        };
        match self.grid_for(r) {
            Some(grid) => grid.candidates(p).iter().any(|&t| near(t)),
            None => self.coarsest().candidates_within(p, r).into_iter().any(near),
        }
    }

    fn contacts_among(&self, candidates: &[u32], p: &Vec3, r: f64, out: &mut Vec<MeshHit>) {
        let start = out.len();
        for &t in candidates {
            let (centre, radius) = self.bounds[t as usize];
            let reach = radius + r;
            if (p - centre).norm_squared() >= reach * reach {
                continue;
            }
            let [a, b, c] = self.mesh.corners(t as usize);
            if (p - a).dot(&self.normals[t as usize]).abs() >= r {
                continue;
            }
            let (q, feature) = closest_point_on_triangle(p, &a, &b, &c);
            let d2 = (p - q).norm_squared();
            if d2 >= r * r {
                continue;
            }
            let positive = (p - a).dot(&self.normals[t as usize]) >= 0.0;
            let kinds = &self.edge_kind[t as usize];
            let ok = match feature {
                Feature::Face => true,
                Feature::Edge(k) => Self::edge_active(kinds[k as usize], positive),
                // A vertex can touch where one of its two edges in this triangle can.
                Feature::Vertex(k) => Self::edge_active(kinds[k as usize], positive) || Self::edge_active(kinds[(k as usize + 2) % 3], positive),
            };
            if !ok {
                continue;
            }
            let tol2 = (1e-9 * r).powi(2);
            if out[start..].iter().any(|h| (h.point - q).norm_squared() <= tol2) {
                continue;
            }
            out.push(MeshHit { triangle: t, point: q });
        }
        if out.len() - start >= 2 {
            Self::keep_real_contacts(p, out, start);
        }
    }

    /// Reduces the closest points of one sphere on one mesh to the contacts it really has,
    /// so that each contact's overlap is continuous as the sphere slides:
    ///
    /// - **Behind a deeper contact's tangent plane** (convex ridges and vertices): a sphere
    ///   outside a convex surface has one nearest point, and every other triangle's closest
    ///   point lies on or behind the tangent plane there. Near a convex ridge, deeply loaded,
    ///   the ridge edge of the facet behind stayed a hit beside the face it shares the ridge
    ///   with, and its direction swept away from the face's normal as the sphere moved over
    ///   the face. Such hits go, whatever their angle.
    /// - **Shallow concave creases** of a faceted surface standing for a smooth one (a
    ///   revolved liner): a sphere near one touches both facets, and the second facet's
    ///   contact switched on with a finite overlap the moment the sphere's foot on it crossed
    ///   the crease — a force and an elastic energy out of nothing each time a loaded sphere
    ///   slid over a crease (the crusher's concave booked as much dissipation as the mantle's
    ///   whole work while rocks were squeezed against it). Hits whose contact directions are
    ///   within 20° of a kept one (`MERGE_COS`) are one contact with it. For two face contacts
    ///   in a crease that angle is the crease's own and does not change as the sphere moves,
    ///   so no contact crosses the threshold with an overlap; real corners (normals further
    ///   apart, in front of each other's tangent planes) keep all their contacts.
    ///
    /// The deepest hit is kept first, then each next-deepest against those kept (ties in
    /// triangle order); the survivors stay in triangle order.
    fn keep_real_contacts(p: &Vec3, out: &mut Vec<MeshHit>, start: usize) {
        let n = out.len() - start;
        let dist2 = |h: &MeshHit| (h.point - p).norm_squared();
        let mut order: Vec<usize> = (start..out.len()).collect();
        order.sort_by(|&a, &b| dist2(&out[a]).total_cmp(&dist2(&out[b])).then(a.cmp(&b)));
        let mut keep = vec![true; out.len()];
        // Kept hits: (point, distance from the centre, unit direction from the centre).
        let mut kept: Vec<(Vec3, f64, Vec3)> = Vec::with_capacity(n);
        for &h in &order {
            let q = out[h].point;
            let d = (q - p).norm();
            let dir_h = (q - p) / d;
            let hidden = kept.iter().any(|(qk, dist_k, dk)| {
                // In front of k's tangent plane means towards the sphere: (q − qk)·(−dk) > 0.
                let in_front = (qk - q).dot(dk) > 1e-9 * dist_k;
                !in_front || dir_h.dot(dk) >= MERGE_COS
            });
            if hidden {
                keep[h] = false;
            } else {
                kept.push((q, d, dir_h));
            }
        }
        crate::particles::retain_flagged(out, &keep);
    }
}

fn classify_edges(mesh: &TriMesh, normals: &[Vec3]) -> Vec<[EdgeKind; 3]> {
    let mut owners: HashMap<(u32, u32), Vec<(usize, usize)>> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            owners.entry((a.min(b), a.max(b))).or_default().push((t, k));
        }
    }
    let mut kinds = vec![[EdgeKind::Boundary; 3]; mesh.triangles.len()];
    for list in owners.values() {
        if list.len() != 2 {
            continue; // boundary or non-manifold: keep active
        }
        let (t1, k1) = list[0];
        let (t2, k2) = list[1];
        let n1 = normals[t1];
        let n2 = normals[t2];
        let kind = if n1.dot(&n2) > 1.0 - 1e-9 {
            EdgeKind::Flat
        } else {
            // Convex if the far vertex of t2 lies below t1's plane.
            let opposite = mesh.vertices[mesh.triangles[t2][(k2 + 2) % 3] as usize];
            let on_edge = mesh.vertices[mesh.triangles[t1][k1] as usize];
            if (opposite - on_edge).dot(&n1) < 0.0 { EdgeKind::Convex } else { EdgeKind::Concave }
        };
        kinds[t1][k1] = kind;
        kinds[t2][k2] = kind;
    }
    kinds
}

/// Mean edge length of a mesh's triangles, m.
fn mean_edge(mesh: &TriMesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            ((b - a).norm() + (c - b).norm() + (a - c).norm()) / 3.0
        })
        .sum::<f64>()
        / mesh.triangles.len().max(1) as f64
}

/// Uniform grid over the mesh's bounding box; each cell lists the triangles whose bounding
/// box, inflated by `reach`, overlaps it, so a sphere only tests its own cell.
#[derive(Clone, Debug)]
struct TriangleGrid {
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    reach: f64,
}

/// Finer grids kept below the one sized for the largest sphere (reach/2, reach/4, …).
const FINER_LEVELS: usize = 3;

impl TriangleGrid {
    /// The grid for `reach` and finer ones at half its reach, a quarter, … while a level still
    /// shrinks the lists a sphere tests: a cell is never smaller than the mean edge, so once
    /// 2·reach is below it only the inflation shrinks (stopped at a quarter of the edge). Every
    /// list keeps its triangles in ascending order and holds every triangle within the grid's
    /// reach of its cell, so any grid whose reach covers a sphere finds the same contacts in
    /// the same order: which grid a sphere uses changes no result. A crusher's progeny and fine
    /// fractions (0.5–1 mm) beside its 2.2 mm feed test a fifth of the triangles.
    fn levels(mesh: &TriMesh, reach: f64) -> Vec<TriangleGrid> {
        let edge = mean_edge(mesh);
        let mut reaches = vec![reach];
        while reaches.len() <= FINER_LEVELS {
            let next = 0.5 * reaches.last().expect("non-empty");
            if next < 0.25 * edge {
                break;
            }
            reaches.push(next);
        }
        reaches.iter().rev().map(|&r| TriangleGrid::new(mesh, r)).collect()
    }

    fn new(mesh: &TriMesh, reach: f64) -> TriangleGrid {
        let (lo, hi) = mesh.bounds();
        let origin = lo - Vec3::repeat(reach);
        let extent = hi - lo + Vec3::repeat(2.0 * reach);
        let mut cell = (2.0 * reach).max(mean_edge(mesh)).max(1e-12);
        // Keep the grid to at most ~2 million cells.
        while (extent / cell).iter().map(|e| e.ceil().max(1.0)).product::<f64>() > 2e6 {
            cell *= 1.5;
        }
        let dims = [0, 1, 2].map(|k| ((extent[k] / cell).ceil() as usize).max(1));
        let ncell = dims[0] * dims[1] * dims[2];
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.corners(t);
            let tlo = a.inf(&b).inf(&c) - Vec3::repeat(reach);
            let thi = a.sup(&b).sup(&c) + Vec3::repeat(reach);
            let i0 = [0, 1, 2].map(|k| (((tlo[k] - origin[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1));
            let i1 = [0, 1, 2].map(|k| (((thi[k] - origin[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1));
            for z in i0[2]..=i1[2] {
                for y in i0[1]..=i1[1] {
                    for x in i0[0]..=i1[0] {
                        lists[(z * dims[1] + y) * dims[0] + x].push(t as u32);
                    }
                }
            }
        }
        let mut start = Vec::with_capacity(ncell + 1);
        let mut items = Vec::new();
        for l in &lists {
            start.push(items.len() as u32);
            items.extend_from_slice(l);
        }
        start.push(items.len() as u32);
        TriangleGrid { origin, cell, dims, start, items, reach }
    }

    /// Triangles of every cell within `r − reach` of p, ascending and without repeats.
    fn candidates_within(&self, p: &Vec3, r: f64) -> Vec<u32> {
        let extra = r - self.reach;
        let lo = [0, 1, 2].map(|k| ((p[k] - extra - self.origin[k]) / self.cell).floor());
        let hi = [0, 1, 2].map(|k| ((p[k] + extra - self.origin[k]) / self.cell).floor());
        let mut out = Vec::new();
        if (0..3).any(|k| hi[k] < 0.0 || lo[k] >= self.dims[k] as f64) {
            return out;
        }
        let clamp = |v: f64, k: usize| (v.max(0.0) as usize).min(self.dims[k] - 1);
        for z in clamp(lo[2], 2)..=clamp(hi[2], 2) {
            for y in clamp(lo[1], 1)..=clamp(hi[1], 1) {
                for x in clamp(lo[0], 0)..=clamp(hi[0], 0) {
                    let c = (z * self.dims[1] + y) * self.dims[0] + x;
                    out.extend_from_slice(&self.items[self.start[c] as usize..self.start[c + 1] as usize]);
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn candidates(&self, p: &Vec3) -> &[u32] {
        let mut idx = [0usize; 3];
        for k in 0..3 {
            let f = (p[k] - self.origin[k]) / self.cell;
            if !(f >= 0.0) || f >= self.dims[k] as f64 {
                return &[];
            }
            idx[k] = f as usize;
        }
        let c = (idx[2] * self.dims[1] + idx[1]) * self.dims[0] + idx[0];
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A revolved liner with 2 mm facets, as a crusher builds it, and spheres from 0.25 to
    /// 2.5 mm all over it: the finer grids' contacts are those of the grid sized for the
    /// largest sphere, bit for bit and in the same order, and the small spheres test far fewer
    /// candidates.
    #[test]
    fn finer_grids_find_the_same_contacts_from_fewer_candidates() {
        use rand::{RngExt, SeedableRng};
        let profile = crate::crusher::liner::Profile::new(vec![(0.040, 0.0), (0.030, 0.030), (0.012, 0.060)]).unwrap();
        let wall = MeshWall::new(profile.revolve(0.0, std::f64::consts::TAU, 2e-3, true), 2.2e-3);
        assert!(wall.grids.len() >= 3, "levels for reaches {:?}", wall.grids.iter().map(|g| g.reach).collect::<Vec<_>>());
        let coarse = wall.coarsest();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let (mut fine_tested, mut coarse_tested, mut contacts) = (0, 0, 0);
        for _ in 0..20_000 {
            let z: f64 = rng.random_range(-0.003..0.063);
            let th = rng.random_range(0.0..std::f64::consts::TAU);
            let r: f64 = rng.random_range(0.25e-3..2.5e-3);
            let rho = profile.radius_at(z.clamp(0.0, 0.06)).unwrap() + rng.random_range(-1.0..1.0) * r;
            let p = Vec3::new(rho * th.cos(), rho * th.sin(), z);
            let mut fine = Vec::new();
            wall.contacts(&p, r, &mut fine);
            let mut reference = Vec::new();
            if r <= coarse.reach {
                wall.contacts_among(coarse.candidates(&p), &p, r, &mut reference);
                if r <= 0.25 * coarse.reach {
                    coarse_tested += coarse.candidates(&p).len();
                    fine_tested += wall.grid_for(r).unwrap().candidates(&p).len();
                }
            } else {
                wall.contacts_among(&coarse.candidates_within(&p, r), &p, r, &mut reference);
            }
            assert_eq!(fine.len(), reference.len(), "at {p:?}, r = {r}");
            for (a, b) in fine.iter().zip(&reference) {
                assert_eq!((a.triangle, a.point.x.to_bits(), a.point.y.to_bits(), a.point.z.to_bits()), (b.triangle, b.point.x.to_bits(), b.point.y.to_bits(), b.point.z.to_bits()));
            }
            if !reference.is_empty() {
                assert!(wall.within(&p, r), "within() misses a contact at {p:?}, r = {r}");
            }
            contacts += fine.len();
        }
        assert!(contacts > 5_000, "spheres touching the liner: {contacts}");
        // Spheres of a quarter of the largest radius: (2 mm cell + 2 × 0.55 mm)² against
        // (4.4 mm + 2 × 2.2 mm)² of liner surface, ≈ 1/8.
        assert!((fine_tested as f64) < 0.25 * coarse_tested as f64, "candidates tested by the small spheres: {fine_tested} with the finer grids, {coarse_tested} with one");
    }

    /// A valley of two 10 × 10 mm facets meeting along the y axis at a 5° concave crease (seen
    /// from above, where the normals point): a shallow crease of a faceted smooth surface.
    fn valley() -> MeshWall {
        let s = 2.5f64.to_radians();
        let (h, w) = (0.01, 0.005);
        let (dz, dx) = (h * s.sin(), h * s.cos());
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        let mesh = TriMesh {
            vertices: vec![v(-dx, -w, dz), v(0.0, -w, 0.0), v(0.0, w, 0.0), v(-dx, w, dz), v(dx, -w, dz), v(dx, w, dz)],
            // Counter-clockwise from above: normals up.
            triangles: vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]],
        };
        MeshWall::new(mesh, 1e-3)
    }

    #[test]
    fn a_sphere_crossing_a_shallow_concave_crease_keeps_one_contact_of_continuous_overlap() {
        // Before the merge, a sphere near the crease got a second facet contact that switched
        // on with a finite overlap as its foot crossed the crease (and doubled the force in
        // the wedge between the two facets' normals through the crease); this test then
        // fails with 2 contacts.
        let m = valley();
        let r = 0.5e-3;
        let z = r - 0.05e-3; // 50 µm into the floor at the crease
        let mut hits = Vec::new();
        let mut last: Option<f64> = None;
        let steps = 400;
        for k in 0..=steps {
            let x = -0.4e-3 + 0.8e-3 * k as f64 / steps as f64;
            let p = Vec3::new(x, 0.0, z);
            hits.clear();
            m.contacts(&p, r, &mut hits);
            assert_eq!(hits.len(), 1, "at x = {x:e}: {} contacts", hits.len());
            let overlap = r - (hits[0].point - p).norm();
            assert!(overlap > 0.0);
            if let Some(prev) = last {
                // The floor rises by tan 2.5° ≈ 0.044 per unit x: 2 µm steps change the
                // overlap by ≤ 0.09 µm; a switched-on contact would jump by ≈ 50 µm.
                assert!((overlap - prev).abs() < 0.2e-6, "overlap jumps {prev:e} → {overlap:e} at x = {x:e}");
            }
            last = Some(overlap);
        }
        // A real corner (90°) keeps both contacts.
        let corner = TriMesh {
            vertices: vec![
                Vec3::new(0.0, -0.005, 0.0),
                Vec3::new(0.01, -0.005, 0.0),
                Vec3::new(0.01, 0.005, 0.0),
                Vec3::new(0.0, 0.005, 0.0),
                Vec3::new(0.0, -0.005, 0.01),
                Vec3::new(0.0, 0.005, 0.01),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [0, 3, 5], [0, 5, 4]],
        };
        let m = MeshWall::new(corner, 1e-3);
        hits.clear();
        m.contacts(&Vec3::new(0.45e-3, 0.0, 0.45e-3), r, &mut hits);
        assert_eq!(hits.len(), 2, "floor and wall of a right-angled corner");
    }

    #[test]
    fn a_deeply_loaded_sphere_crossing_a_convex_ridge_keeps_one_contact_of_continuous_overlap() {
        // A roof of two facets meeting along the y axis at a 5° convex ridge (a revolved
        // mantle's facets seen from the chamber). A sphere 40 % of its radius into the roof,
        // moved across the ridge: before, the ridge edge of the facet behind stayed a second
        // hit whose direction swept away from the face's normal, and it switched on with
        // ≈ 0.4 r of overlap where that angle passed the 20° of the crease merge (the crusher's
        // mantle made 8 mJ out of nothing in one step that way). Now: one contact throughout,
        // its overlap continuous.
        let s = 2.5f64.to_radians();
        let (h, w) = (0.01, 0.005);
        let (dz, dx) = (h * s.sin(), h * s.cos());
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        let mesh =
            TriMesh { vertices: vec![v(-dx, -w, -dz), v(0.0, -w, 0.0), v(0.0, w, 0.0), v(-dx, w, -dz), v(dx, -w, -dz), v(dx, w, -dz)], triangles: vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]] };
        let m = MeshWall::new(mesh, 1e-3);
        let r = 0.5e-3;
        let mut hits = Vec::new();
        let mut last: Option<f64> = None;
        let steps = 800;
        for k in 0..=steps {
            let x = -0.6e-3 + 1.2e-3 * k as f64 / steps as f64;
            // 0.2 mm into the facet below the sphere, wherever it is.
            let p = Vec3::new(x, 0.0, 0.3e-3 - x.abs() * s.tan());
            hits.clear();
            m.contacts(&p, r, &mut hits);
            assert_eq!(hits.len(), 1, "at x = {x:e}: {} contacts", hits.len());
            let overlap = r - (hits[0].point - p).norm();
            if let Some(prev) = last {
                assert!((overlap - prev).abs() < 0.2e-6, "overlap jumps {prev:e} → {overlap:e} at x = {x:e}");
            }
            last = Some(overlap);
        }
        // A convex right-angled edge seen from outside: one nearest point, one contact.
        let edge = TriMesh {
            vertices: vec![v(0.0, -w, 0.0), v(-0.01, -w, 0.0), v(-0.01, w, 0.0), v(0.0, w, 0.0), v(0.0, -w, -0.01), v(0.0, w, -0.01)],
            triangles: vec![[0, 2, 1], [0, 3, 2], [0, 4, 5], [0, 5, 3]],
        };
        let m = MeshWall::new(edge, 1e-3);
        for x in [0.1e-3, 0.3e-3] {
            hits.clear();
            m.contacts(&Vec3::new(x, 0.0, 0.2e-3), r, &mut hits);
            assert_eq!(hits.len(), 1, "sphere at x = {x:e} by a convex edge: {hits:?}");
        }
    }
}
