//! A bounding-volume hierarchy over the scene's world-space triangles: the ray-cast oracle's
//! acceleration structure and the hemi-cube's culling structure (one tree for both, which is
//! why it is prtref's own: the hemi-cube needs to walk the nodes with its own plane tests).
//!
//! Build: recursive median split of triangle centroids along the longest axis of their bounds,
//! leaves of at most 4 triangles. Ties are broken by triangle index, so the tree — and with it
//! every traversal order — is the same on every run and machine.

use glam::DVec3;

#[derive(Clone, Copy, Debug)]
pub struct Node {
    pub lo: DVec3,
    pub hi: DVec3,
    /// Leaf: first index into `order`; inner: index of the left child (right = left + 1).
    pub first: u32,
    /// Leaf: triangle count (> 0); inner: 0.
    pub count: u32,
}

pub struct Bvh {
    pub nodes: Vec<Node>,
    /// The original id of each stored triangle (leaf order).
    pub order: Vec<u32>,
    /// Triangle corners in leaf order: a leaf holds tris[first..first + count].
    pub tris: Vec<[DVec3; 3]>,
}

/// Leaf size: of 4, 8 and 16, 8 was the fastest for the hemi-cube walk on the car.
const LEAF: usize = 8;

impl Bvh {
    pub fn build(tris: Vec<[DVec3; 3]>) -> Bvh {
        let n = tris.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let centroids: Vec<DVec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut nodes = Vec::with_capacity(2 * n.div_ceil(LEAF) + 1);
        nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, first: 0, count: 0 });
        // (node index, range start, range end)
        let mut stack = vec![(0usize, 0usize, n)];
        while let Some((ni, s, e)) = stack.pop() {
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            let (mut clo, mut chi) = (lo, hi);
            for &t in &order[s..e] {
                for p in &tris[t as usize] {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
                clo = clo.min(centroids[t as usize]);
                chi = chi.max(centroids[t as usize]);
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
            if e - s <= LEAF {
                nodes[ni].first = s as u32;
                nodes[ni].count = (e - s) as u32;
                continue;
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = s + (e - s) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]).then(a.cmp(&b))
            });
            let left = nodes.len();
            nodes.push(Node { lo, hi, first: 0, count: 0 });
            nodes.push(Node { lo, hi, first: 0, count: 0 });
            nodes[ni].first = left as u32;
            nodes[ni].count = 0;
            stack.push((left + 1, mid, e));
            stack.push((left, s, mid));
        }
        // Store the triangles in leaf order, so a walk reads them from consecutive memory;
        // `order` keeps the original ids.
        let tris = order.iter().map(|&t| tris[t as usize]).collect();
        Bvh { nodes, order, tris }
    }

    pub fn len(&self) -> usize {
        self.tris.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_triangle_in_one_leaf_inside_its_boxes() {
        let mut tris = vec![];
        for i in 0..1000 {
            let f = i as f64;
            let p = DVec3::new((f * 0.37).sin() * 10.0, (f * 0.11).cos() * 3.0, f * 0.01);
            tris.push([p, p + DVec3::X * 0.1, p + DVec3::Y * 0.2]);
        }
        let bvh = Bvh::build(tris);
        let mut seen = vec![0; 1000];
        let mut stack = vec![(0usize, DVec3::splat(f64::NEG_INFINITY), DVec3::splat(f64::INFINITY))];
        while let Some((ni, plo, phi)) = stack.pop() {
            let n = bvh.nodes[ni];
            assert!(n.lo.cmpge(plo).all() && n.hi.cmple(phi).all(), "child box inside parent");
            if n.count > 0 {
                for k in n.first as usize..(n.first + n.count) as usize {
                    seen[bvh.order[k] as usize] += 1;
                    for p in &bvh.tris[k] {
                        assert!(p.cmpge(n.lo).all() && p.cmple(n.hi).all());
                    }
                }
            } else {
                stack.push((n.first as usize, n.lo, n.hi));
                stack.push((n.first as usize + 1, n.lo, n.hi));
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
    }
}
