//! Naive surface nets: a closed, smooth triangle mesh of the zero level set of a signed distance
//! function.
//!
//! One vertex per grid cell the surface crosses (the mean of its edge crossings, then projected
//! onto the surface along the gradient), one quad per crossed grid edge. Unlike marching cubes it
//! needs no case table and gives evenly spaced vertices, which skins and shades smoothly.

use glam::{UVec3, Vec3};

/// A triangle mesh with per-vertex normals (unit, from the field's gradient).
#[derive(Debug, Clone, Default)]
pub struct IsoMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Counter-clockwise triangles seen from outside (where the field is positive).
    pub indices: Vec<u32>,
}

/// The sampling grid: `dims` points along each axis, `cell` apart, starting at `origin`.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    pub origin: Vec3,
    pub cell: f32,
    pub dims: UVec3,
}

impl Grid {
    fn index(&self, x: u32, y: u32, z: u32) -> usize {
        (x as usize) + self.dims.x as usize * ((y as usize) + self.dims.y as usize * z as usize)
    }

    fn point(&self, x: u32, y: u32, z: u32) -> Vec3 {
        self.origin + self.cell * Vec3::new(x as f32, y as f32, z as f32)
    }
}

/// Points per side of the blocks whose centre decides whether a block can hold surface.
const BLOCK: u32 = 8;

/// Samples `sdf` on the grid. Blocks whose centre is far from the surface are filled with the
/// centre value instead of being evaluated point by point (`lipschitz` bounds how fast the field
/// changes, so the test is safe for fields that are not exact distances).
fn sample(grid: &Grid, lipschitz: f32, sdf: &dyn Fn(Vec3) -> f32) -> Vec<f32> {
    let mut values = vec![0.0f32; (grid.dims.x * grid.dims.y * grid.dims.z) as usize];
    let blocks = (grid.dims + UVec3::splat(BLOCK - 1)) / BLOCK;
    let half_diagonal = grid.cell * BLOCK as f32 * 0.5 * 3f32.sqrt();
    for bz in 0..blocks.z {
        for by in 0..blocks.y {
            for bx in 0..blocks.x {
                let lo = UVec3::new(bx, by, bz) * BLOCK;
                let hi = (lo + UVec3::splat(BLOCK)).min(grid.dims);
                let centre = grid.origin
                    + grid.cell * (lo.as_vec3() + (hi - lo).as_vec3() * 0.5 - Vec3::splat(0.5));
                let d = sdf(centre);
                let far = d.abs() > lipschitz * (half_diagonal + 2.0 * grid.cell);
                for z in lo.z..hi.z {
                    for y in lo.y..hi.y {
                        for x in lo.x..hi.x {
                            values[grid.index(x, y, z)] =
                                if far { d } else { sdf(grid.point(x, y, z)) };
                        }
                    }
                }
            }
        }
    }
    values
}

/// Gradient of `sdf` by central differences.
fn gradient(sdf: &dyn Fn(Vec3) -> f32, p: Vec3, eps: f32) -> Vec3 {
    let dx = sdf(p + Vec3::X * eps) - sdf(p - Vec3::X * eps);
    let dy = sdf(p + Vec3::Y * eps) - sdf(p - Vec3::Y * eps);
    let dz = sdf(p + Vec3::Z * eps) - sdf(p - Vec3::Z * eps);
    Vec3::new(dx, dy, dz) / (2.0 * eps)
}

/// Meshes the surface `sdf = 0` (negative inside). The surface must not touch the grid's faces.
pub fn mesh(grid: &Grid, lipschitz: f32, sdf: &dyn Fn(Vec3) -> f32) -> IsoMesh {
    let values = sample(grid, lipschitz, sdf);
    let d = grid.dims;
    let mut cell_vertex = vec![u32::MAX; values.len()];
    let mut out = IsoMesh::default();
    const CORNERS: [UVec3; 8] = [
        UVec3::new(0, 0, 0),
        UVec3::new(1, 0, 0),
        UVec3::new(0, 1, 0),
        UVec3::new(1, 1, 0),
        UVec3::new(0, 0, 1),
        UVec3::new(1, 0, 1),
        UVec3::new(0, 1, 1),
        UVec3::new(1, 1, 1),
    ];
    const EDGES: [(usize, usize); 12] = [
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ];
    // One vertex per crossed cell.
    for z in 0..d.z - 1 {
        for y in 0..d.y - 1 {
            for x in 0..d.x - 1 {
                let v: [f32; 8] = std::array::from_fn(|c| {
                    let k = UVec3::new(x, y, z) + CORNERS[c];
                    values[grid.index(k.x, k.y, k.z)]
                });
                let inside = v.iter().filter(|&&s| s < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                let mut sum = Vec3::ZERO;
                let mut n = 0.0;
                for (a, b) in EDGES {
                    if (v[a] < 0.0) != (v[b] < 0.0) {
                        let t = v[a] / (v[a] - v[b]);
                        sum += CORNERS[a].as_vec3().lerp(CORNERS[b].as_vec3(), t);
                        n += 1.0;
                    }
                }
                let mut p = grid.point(x, y, z) + grid.cell * (sum / n);
                // Project onto the surface: smooth, exact positions and no stair-steps.
                for _ in 0..3 {
                    let g = gradient(sdf, p, grid.cell * 0.25);
                    let g2 = g.length_squared();
                    if g2 < 1e-12 {
                        break;
                    }
                    let step = (sdf(p) * g / g2).clamp_length_max(grid.cell);
                    p -= step;
                }
                let normal = gradient(sdf, p, grid.cell * 0.25).normalize_or(Vec3::Y);
                cell_vertex[grid.index(x, y, z)] = out.positions.len() as u32;
                out.positions.push(p);
                out.normals.push(normal);
            }
        }
    }
    // One quad per crossed grid edge, joining the four cells around it.
    for z in 1..d.z - 1 {
        for y in 1..d.y - 1 {
            for x in 1..d.x - 1 {
                let here = values[grid.index(x, y, z)];
                for axis in 0..3 {
                    let step = UVec3::AXES[axis];
                    let next = UVec3::new(x, y, z) + step;
                    if next.x >= d.x || next.y >= d.y || next.z >= d.z {
                        continue;
                    }
                    let there = values[grid.index(next.x, next.y, next.z)];
                    if (here < 0.0) == (there < 0.0) {
                        continue;
                    }
                    // The two other axes, in cyclic order so the quad winds consistently.
                    let u = UVec3::AXES[(axis + 1) % 3];
                    let w = UVec3::AXES[(axis + 2) % 3];
                    let base = UVec3::new(x, y, z);
                    let cells = [base - u - w, base - w, base, base - u];
                    let quad: [u32; 4] = std::array::from_fn(|i| {
                        cell_vertex[grid.index(cells[i].x, cells[i].y, cells[i].z)]
                    });
                    if quad.contains(&u32::MAX) {
                        continue;
                    }
                    let [a, b, c, e] = if here < 0.0 {
                        quad
                    } else {
                        [quad[0], quad[3], quad[2], quad[1]]
                    };
                    // Split along the shorter diagonal.
                    let pa = out.positions[a as usize];
                    let pb = out.positions[b as usize];
                    let pc = out.positions[c as usize];
                    let pe = out.positions[e as usize];
                    if pa.distance_squared(pc) <= pb.distance_squared(pe) {
                        out.indices.extend_from_slice(&[a, b, c, a, c, e]);
                    } else {
                        out.indices.extend_from_slice(&[a, b, e, b, c, e]);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_is_closed_outward_and_on_the_surface() {
        let grid = Grid {
            origin: Vec3::splat(-1.5),
            cell: 0.1,
            dims: UVec3::splat(31),
        };
        let sphere = |p: Vec3| p.length() - 1.0;
        let m = mesh(&grid, 1.0, &sphere);
        assert!(m.positions.len() > 500);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(
                (p.length() - 1.0).abs() < 1e-3,
                "vertex off the surface: {p}"
            );
            assert!(n.dot(p.normalize()) > 0.99);
        }
        // Signed volume by the divergence theorem: positive means outward (CCW) winding.
        let volume: f32 = m
            .indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|i| m.positions[t[i] as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let exact = 4.0 / 3.0 * std::f32::consts::PI;
        assert!((volume - exact).abs() / exact < 0.02, "volume {volume}");
        // Closed: every edge is shared by exactly two triangles.
        let mut edges = std::collections::HashMap::new();
        for t in m.indices.chunks_exact(3) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&n| n == 2));
    }
}
