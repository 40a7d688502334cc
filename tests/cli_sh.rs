//! The `prtref sh` commands end to end: output format, exit codes (2 for usage, 1 for failures),
//! and messages that name what failed.

mod common;

use common::{prtref, temp_dir};

#[test]
fn basis_at_the_pole() {
    let (code, out, _) = prtref(&["sh", "basis", "--bands", "4", "--dir", "0,0,1"]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "l,m,index,value");
    assert_eq!(lines.len(), 17);
    let y00: f64 = lines[1].split(',').nth(3).unwrap().parse().unwrap();
    assert_eq!(y00, 0.28209479177387814);
    // Every m ≠ 0 value is exactly zero at the pole, printed without a sign.
    assert_eq!(lines[2], "1,-1,1,0e0");
}

#[test]
fn basis_from_csv() {
    let d = temp_dir("dirs");
    let f = d.join("dirs.csv");
    std::fs::write(&f, "x,y,z\n1,0,0\n0,2,0\n").unwrap();
    let (code, out, err) = prtref(&["sh", "basis", "--bands", "2", "--dirs", f.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "x,y,z,l,m,index,value");
    assert_eq!(lines.len(), 1 + 2 * 4);
    assert!(lines[4].starts_with("1,0,0,1,1,3,-4.88602511902919"), "{}", lines[4]);
    std::fs::write(&f, "1,0,0\n0,0,0\n").unwrap();
    let (code, _, err) = prtref(&["sh", "basis", "--bands", "2", "--dirs", f.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("dirs.csv:2") && err.contains("zero length"), "{err}");
    std::fs::write(&f, "1,0,0\n1,zz,0\n").unwrap();
    let (code, _, err) = prtref(&["sh", "basis", "--bands", "2", "--dirs", f.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("dirs.csv:2") && err.contains("zz"), "{err}");
    let (code, _, err) = prtref(&["sh", "basis", "--bands", "2", "--dirs", "/nonexistent/dirs.csv"]);
    assert_eq!(code, 1);
    assert!(err.contains("/nonexistent/dirs.csv"), "{err}");
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["sh", "basis", "--bands", "4"][..],
        &["sh", "basis", "--bands", "0", "--dir", "0,0,1"],
        &["sh", "basis", "--bands", "4", "--dir", "0,0"],
        &["sh", "basis", "--bands", "4", "--dir", "nan,0,1"],
        &["sh", "basis", "--bands", "99999999999", "--dir", "0,0,1"],
        &["sh", "project", "--light", "cone:0,0,1", "--bands", "4"],
        &["sh", "project", "--light", "directional:0,0,1", "--bands", "4"],
        &["sh", "project", "--light", "green", "--bands", "4", "--samples", "0"],
        &["sh", "frobnicate"],
    ] {
        let (code, _, err) = prtref(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(!err.is_empty());
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn project_closed_form_and_monte_carlo() {
    let (code, out, _) = prtref(&["sh", "project", "--light", "cosine:0,0,1", "--bands", "3", "--closed-form"]);
    assert_eq!(code, 0);
    let c: Vec<f64> = out.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    assert_eq!(c.len(), 9);
    assert!((c[0] - std::f64::consts::PI.sqrt() / 2.0).abs() < 1e-15);
    let (code, out2, _) = prtref(&["sh", "project", "--light", "cosine:0,0,1", "--bands", "3", "--samples", "40000"]);
    assert_eq!(code, 0);
    let m: Vec<f64> = out2.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    for i in 0..9 {
        assert!((c[i] - m[i]).abs() < 2e-3, "i={i}");
    }
    // Same seed, same bits.
    let (_, out3, _) = prtref(&["sh", "project", "--light", "cosine:0,0,1", "--bands", "3", "--samples", "40000"]);
    assert_eq!(out2, out3);
}

#[test]
fn environment_map_light() {
    let d = temp_dir("env");
    let f = d.join("const.png");
    image::RgbImage::from_pixel(16, 8, image::Rgb([255, 255, 255])).save(&f).unwrap();
    let (code, out, err) = prtref(&["sh", "project", "--light", &format!("env:{}", f.display()), "--bands", "2"]);
    assert_eq!(code, 0, "{err}");
    let c: Vec<f64> = out.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse().unwrap()).collect();
    // A white map is the constant 1 (luminance weights sum to 1): c_0 = 2√π, the rest ~0.
    assert!((c[0] - 2.0 * std::f64::consts::PI.sqrt()).abs() < 1e-6, "{c:?}");
    assert!(c[1..].iter().all(|v| v.abs() < 0.02), "{c:?}");
    let (code, _, err) =
        prtref(&["sh", "project", "--light", &format!("env:{}", f.display()), "--bands", "2", "--closed-form"]);
    assert_eq!(code, 2);
    assert!(err.contains("closed-form"), "{err}");
    std::fs::write(d.join("bad.png"), b"not a png").unwrap();
    let (code, _, err) =
        prtref(&["sh", "project", "--light", &format!("env:{}", d.join("bad.png").display()), "--bands", "2"]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.png"), "{err}");
}
