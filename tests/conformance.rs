//! The conformance kit: its own images pass every rule; a backend with one emulated mistake
//! fails that mistake's rule and no other; a latitude GL allows (a y-down window, 4-bit
//! snapping) passes all;
//! the command's exit codes.

mod common;

use std::collections::BTreeSet;

use common::{prtref, temp_dir};
use prtref::conformance::{self, Emulation};

fn failing(kit: &std::path::Path, theirs: &std::path::Path) -> BTreeSet<String> {
    conformance::check(kit, theirs).unwrap().into_iter().filter(|v| !v.pass).map(|v| v.rule).collect()
}

#[test]
fn each_mistake_fails_exactly_its_rule() {
    let d = temp_dir("conformance-kit");
    let kit = d.join("kit");
    let cases = conformance::write_kit(&kit).unwrap();
    let rules: BTreeSet<String> = cases.iter().map(|c| c.rule.clone()).collect();
    // Every mistake names a rule of the kit, and every rule has a mistake that breaks it.
    let broken: BTreeSet<String> = Emulation::ALL.iter().filter_map(|e| e.breaks()).map(String::from).collect();
    assert_eq!(broken, rules);
    // prtref's own drawing passes, at zero error.
    let own = d.join("own");
    conformance::draw_kit(&kit, &own, None).unwrap();
    let verdicts = conformance::check(&kit, &own).unwrap();
    assert!(verdicts.iter().all(|v| v.pass && v.bad_pixels == 0 && v.worst.is_none()), "{verdicts:#?}");
    // The specification engine draws the same bytes.
    let spec = d.join("spec");
    prtref::raster::Engine::Spec.with(|| conformance::draw_kit(&kit, &spec, None)).unwrap();
    for v in conformance::check(&kit, &spec).unwrap() {
        assert!(v.worst.is_none(), "{} differs under the spec engine: {v:?}", v.rule);
    }
    for e in Emulation::ALL {
        let out = d.join(e.name());
        conformance::draw_kit(&kit, &out, Some(e)).unwrap();
        let want: BTreeSet<String> = e.breaks().into_iter().map(String::from).collect();
        assert_eq!(failing(&kit, &out), want, "{}: {}", e.name(), e.what());
    }
}

#[test]
fn the_command_checks_and_exits_like_compare() {
    let d = temp_dir("conformance-cli");
    let (kit, theirs) = (d.join("kit"), d.join("theirs"));
    let (code, out, err) = prtref(&["conformance", "--out", kit.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("coverage.shared_edges") && out.contains("fig9.specular_test"), "{out}");
    let rules = conformance::kit_rules(&kit).unwrap();
    std::fs::create_dir_all(&theirs).unwrap();
    for r in &rules {
        std::fs::copy(kit.join(r).join("reference.png"), theirs.join(format!("{r}.png"))).unwrap();
    }
    let check = |extra: &[&str]| {
        let mut args = vec!["conformance", "--check", theirs.to_str().unwrap(), "--kit", kit.to_str().unwrap()];
        args.extend_from_slice(extra);
        prtref(&args)
    };
    let (code, out, _) = check(&[]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains(&format!("{} of {} rules pass", rules.len(), rules.len())), "{out}");
    // One broken rule: exit 1, its row says FAIL with the worst pixel, the others pass.
    let (code, _, err) = prtref(&[
        "conformance",
        "--draw",
        "--kit",
        kit.to_str().unwrap(),
        "--out",
        theirs.to_str().unwrap(),
        "--emulate",
        "swapped-stencil-ops",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = check(&["--json"]);
    assert_eq!(code, 1, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let rows = v["rules"].as_array().unwrap();
    let failed: Vec<&str> = rows.iter().filter(|r| r["pass"] == false).map(|r| r["rule"].as_str().unwrap()).collect();
    assert_eq!(failed, ["stencil.operations"]);
    let row = rows.iter().find(|r| r["rule"] == "stencil.operations").unwrap();
    assert!(row["bad_pixels"].as_u64().unwrap() > 0 && row["worst"]["levels"].as_f64().unwrap() > 0.0);
    // A missing image is bad input: exit 2, naming the file.
    std::fs::remove_file(theirs.join("texture.lod.png")).unwrap();
    let (code, _, err) = check(&[]);
    assert_eq!(code, 2);
    assert!(err.contains("texture.lod.png"), "{err}");
    let (code, _, err) =
        prtref(&["conformance", "--draw", "--kit", kit.to_str().unwrap(), "--out", "x", "--emulate", "nope"]);
    assert_eq!(code, 2, "{err}");
}

/// docs/conformance.md lists every rule of the kit with the tolerance the kit checks.
#[test]
fn the_documented_rules_are_the_kit_s() {
    let doc =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/conformance.md")).unwrap();
    for (case, _) in conformance::cases::all() {
        let t = case.tolerance;
        let row = format!("| `{}` | {} | {} / {} |", case.rule, case.section, t.levels, t.max_bad_pixels);
        assert!(doc.contains(&row), "docs/conformance.md lacks the row {row}");
        let emulate = Emulation::ALL.iter().find(|e| e.breaks() == Some(case.rule.as_str())).unwrap();
        assert!(
            doc.contains(&format!("| `{}` |", emulate.name())) || doc.contains(&format!("`{}` |\n", emulate.name()))
        );
    }
}
