//! `prtref compare` as another project's CI would use it: exit 0 within tolerance, 1 over it,
//! 2 on bad input; JSON and the heat map.

mod common;

use common::prtref;

/// `prtref compare ARGS`.
fn run(args: &[&str]) -> (i32, String, String) {
    prtref(&[&["compare"], args].concat())
}

#[test]
fn exit_codes_json_and_heat_map() {
    let d = std::env::temp_dir().join(format!("prtref-compare-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let a = image::RgbaImage::from_pixel(8, 8, image::Rgba([100, 100, 100, 255]));
    let mut b = a.clone();
    b.put_pixel(3, 3, image::Rgba([103, 100, 100, 255]));
    let (pa, pb) = (d.join("a.png"), d.join("b.png"));
    a.save(&pa).unwrap();
    b.save(&pb).unwrap();
    let (sa, sb) = (pa.to_str().unwrap(), pb.to_str().unwrap());
    assert_eq!(run(&[sa, sa]).0, 0);
    assert_eq!(run(&[sa, sb, "--tolerance", "2"]).0, 1);
    assert_eq!(run(&[sa, sb, "--tolerance", "2", "--max-bad-pixels", "1"]).0, 0);
    assert_eq!(run(&[sa, sb, "--tolerance", "3"]).0, 0);
    let heat = d.join("heat.png");
    let (code, out, _) = run(&[sa, sb, "--json", "--diff", heat.to_str().unwrap(), "--tolerance", "8"]);
    assert_eq!(code, 0);
    assert!(out.contains("\"over_1\": 1") && out.contains("\"over_8\": 0") && out.contains("\"pass\": true"), "{out}");
    let h = image::open(&heat).unwrap().to_rgba8();
    assert_ne!(h.get_pixel(3, 3).0, [0, 0, 0, 255]);
    assert_eq!(h.get_pixel(0, 0).0, [0, 0, 0, 255]);
    // Bad input: different sizes, unreadable file.
    image::RgbaImage::new(4, 4).save(d.join("small.png")).unwrap();
    let (code, _, err) = run(&[sa, d.join("small.png").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("8×8") && err.contains("4×4"), "{err}");
    let (code, _, err) = run(&[sa, "/nonexistent/x.png"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/x.png"), "{err}");
    assert_eq!(run(&[sa, sa, "--background", "1,2"]).0, 2);
}

/// `--edge-mask`: pixels the mask marks are counted apart, not against --max-bad-pixels.
#[test]
fn an_edge_mask_takes_its_pixels_out_of_the_count() {
    let d = common::temp_dir("compare-mask");
    let a = image::RgbaImage::from_pixel(8, 8, image::Rgba([100, 100, 100, 255]));
    let mut b = a.clone();
    b.put_pixel(2, 2, image::Rgba([200, 100, 100, 255]));
    b.put_pixel(6, 6, image::Rgba([0, 100, 100, 255]));
    let mut mask = image::GrayImage::new(8, 8);
    mask.put_pixel(2, 2, image::Luma([255]));
    let (pa, pb, pm) = (d.join("a.png"), d.join("b.png"), d.join("m.png"));
    a.save(&pa).unwrap();
    b.save(&pb).unwrap();
    mask.save(&pm).unwrap();
    let (sa, sb, sm) = (pa.to_str().unwrap(), pb.to_str().unwrap(), pm.to_str().unwrap());
    let run = |args: &[&str]| common::prtref(&[&["compare", sa, sb], args].concat());
    assert_eq!(run(&["--tolerance", "2"]).0, 1);
    assert_eq!(run(&["--tolerance", "2", "--edge-mask", sm]).0, 1); // (6, 6) is interior
    assert_eq!(run(&["--tolerance", "2", "--edge-mask", sm, "--max-bad-pixels", "1"]).0, 0);
    let (code, out, _) = run(&["--tolerance", "2", "--edge-mask", sm, "--json", "--max-bad-pixels", "1"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!((v["interior_over_tolerance"].as_u64(), v["edge_over_tolerance"].as_u64()), (Some(1), Some(1)));
    let small = d.join("small.png");
    image::GrayImage::new(4, 4).save(&small).unwrap();
    let (code, _, err) = run(&["--edge-mask", small.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("small.png") && err.contains("4×4"), "{err}");
}
