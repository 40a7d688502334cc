use prtref::raster::*;
struct PassVs;
impl VertexShader<4> for PassVs {
    type Vertex = [f32; 8];
    fn shade(&self, v: &[f32; 8]) -> VsOut<4> {
        VsOut { position: [v[0], v[1], v[2], v[3]], varyings: [v[4], v[5], v[6], v[7]] }
    }
}
struct FlatFs;
impl FragmentShader<4> for FlatFs {
    fn shade(&self, f: &Fragment<4>) -> Option<[f32; 4]> {
        Some([f.varyings[0], f.varyings[1], 0.5, 1.0])
    }
}
fn rng(seed: &mut u64) -> f32 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 40) as f32 / (1u64 << 24) as f32
}
fn main() {
    let (w, h) = (1280usize, 720usize);
    let mut s = 0x1234_5678u64;
    let mut verts = Vec::new();
    let (lx, ly) = (2.0 * 4.5 / w as f32, 2.0 * 4.5 / h as f32);
    for _ in 0..100_000 {
        let (x, y, z) = (rng(&mut s) * 1.98 - 0.99, rng(&mut s) * 1.98 - 0.99, rng(&mut s) * 1.8 - 0.9);
        verts.push([x, y, z, 1.0, 0.5, 0.2, 0.0, 0.0]);
        verts.push([x + lx, y, z, 1.0, 0.5, 0.4, 0.0, 0.0]);
        verts.push([x, y + ly, z, 1.0, 0.5, 0.6, 0.0, 0.0]);
    }
    let sorted = std::env::args().any(|a| a == "sorted");
    if sorted {
        let mut tris: Vec<[[f32; 8]; 3]> = verts.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        tris.sort_by(|a, b| {
            let ka = (((a[0][1] + 1.0) * 5.6) as i32, ((a[0][0] + 1.0) * 10.0) as i32);
            let kb = (((b[0][1] + 1.0) * 5.6) as i32, ((b[0][0] + 1.0) * 10.0) as i32);
            ka.cmp(&kb)
        });
        verts = tris.into_iter().flatten().collect();
    }
    let idx: Vec<u32> = (0..300_000).collect();
    let mut fb = Framebuffer::new(w, h, Attachments::COLOR_DEPTH).unwrap();
    let p = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for (name, cull, color) in [
        ("cull all", CullFace::FrontAndBack, true),
        ("depth only", CullFace::None, false),
        ("full", CullFace::None, true),
    ] {
        let mut st = RasterState::new(w, h).with_depth(CompareFunc::Less, true);
        st.cull = cull;
        if !color {
            st.color_mask = [false; 4];
        }
        let t = std::time::Instant::now();
        for _ in 0..10 {
            p.install(|| {
                fb.clear_depth(1.0);
                draw(&mut fb, &st, &PassVs, &FlatFs, &verts, &idx, Topology::Triangles, Exec::Parallel).unwrap()
            });
        }
        println!("{name}: {:.2} ms", t.elapsed().as_secs_f64() * 100.0);
    }
}
