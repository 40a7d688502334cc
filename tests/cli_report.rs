//! `prtref report --quick` end to end on the generated boxes scene: every table, plot and the
//! markdown are written, the measured convergence slopes are where theory puts them, errors fall
//! with N, and bad arguments fail with a message.

mod common;

use common::{prtref, temp_dir};

fn csv(path: &std::path::Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn quick_report_writes_tables_plots_and_sane_numbers() {
    let out = temp_dir("quick");
    let cache = temp_dir("cache");
    let (code, stdout, stderr) = prtref(&[
        "report",
        "models/boxes.toml",
        "--quick",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    for f in ["report.md", "transfer.csv", "convergence.csv", "bands.csv", "light.csv"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for f in ["transfer.png", "convergence.png", "bands.png", "bands_coefficients.png", "light.png"] {
        let img = image::open(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(img.width() > 400 && img.height() > 300, "{f}");
    }
    // Transfer: the N sweep at R = 64 gets better with N; some row is on the front.
    let t = csv(&out.join("transfer.csv"));
    let col = |name: &str| t[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("column {name}"));
    let (n, r, err, front) = (col("N"), col("R"), col("coeff rel L2"), col("front"));
    let sweep: Vec<(usize, f64)> = t[1..]
        .iter()
        .filter(|row| row[r] == "64")
        .map(|row| (row[n].parse().unwrap(), row[err].parse().unwrap()))
        .collect();
    assert!(sweep.len() >= 3);
    for w in sweep.windows(2) {
        assert!(w[0].0 < w[1].0 && w[1].1 < w[0].1, "error must fall with N: {sweep:?}");
    }
    assert!(t[1..].iter().any(|row| row[front] == "1"));
    // Convergence: stratified between N^-0.7 and N^-1.2, plain random near N^-0.5.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let slope = |name: &str| -> f64 {
        let line = md.lines().find(|l| l.starts_with(&format!("- {name}: measured RMS slope"))).expect(name);
        line.split_whitespace().nth(5).unwrap().parse().unwrap()
    };
    let (s, r) = (slope("stratified"), slope("random"));
    assert!((-1.2..=-0.7).contains(&s), "stratified slope {s}");
    assert!((-0.7..=-0.3).contains(&r), "random slope {r}");
    // Bands: the truncation error of the shading falls from B = 1 to B = 8.
    let b = csv(&out.join("bands.csv"));
    let e1: f64 = b[1][3].parse().unwrap();
    let e8: f64 = b[8][3].parse().unwrap();
    assert!(e8 < 0.2 * e1, "shading truncation B=1 {e1}, B=8 {e8}");
    // Light: rotation reproduces the closed form; Monte Carlo with 10⁴ samples is within 10 %.
    let l = csv(&out.join("light.csv"));
    let rot = l.iter().find(|row| row[0].starts_with("SH rotation")).unwrap();
    assert!(rot[3].parse::<f64>().unwrap() < 1e-12);
    let mc = l.iter().find(|row| row[0] == "Monte Carlo N=10000").unwrap();
    assert!(mc[3].parse::<f64>().unwrap() < 0.1);
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&cache);
}

#[test]
fn bad_report_arguments() {
    let (code, _, err) = prtref(&["report", "models/boxes.toml", "--vertices", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--vertices"), "{err}");
    let (code, _, err) = prtref(&["report", "models/boxes.toml", "--ref-samples", "10"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = prtref(&["report", "no/such/scene.toml", "--quick"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no/such/scene.toml"), "{err}");
    // A scene with nothing shadowed has nothing to report on.
    let d = temp_dir("noshadow");
    std::fs::create_dir_all(&d).unwrap();
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        "[[object]]\nname = \"f\"\nprocedural = { kind = \"floor\", size = 1.0, divisions = 2, y = 0.0 }\ntransfer = \"none\"\n",
    )
    .unwrap();
    let (code, _, err) = prtref(&["report", scene.to_str().unwrap(), "--quick", "--quiet"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("shadowed"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
