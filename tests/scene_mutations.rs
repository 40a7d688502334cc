//! Structure-aware mutations of the shipped scenes: one field of a scene file deleted or made
//! NaN, ±inf, −0, huge, empty or of the wrong type. Each mutant is either refused with a
//! message that names the field (or the table it sits in), or accepted and rendered to a float
//! image whose every value is finite. A wrong image with exit 0 is what a reference must never
//! give.

mod common;

use std::path::Path;

use prtref::render::{self, frame::Renderer};
use prtref::scene::{Scene, SceneFile};
use toml::Value;

/// Every leaf of a TOML document with its path of keys and indices.
fn leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match v {
        Value::Table(t) => t.get_mut(k).unwrap(),
        Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        _ => unreachable!(),
    })
}

/// The mutations of one leaf: None deletes it.
fn mutations(leaf: &Value) -> Vec<(&'static str, Option<Value>)> {
    let num = |x: f64| Some(Value::Float(x));
    let mut m = vec![
        ("deleted", None),
        ("NaN", num(f64::NAN)),
        ("inf", num(f64::INFINITY)),
        ("-inf", num(f64::NEG_INFINITY)),
        ("-0", num(-0.0)),
        ("1e300", num(1e300)),
        ("a string", Some(Value::String("x".into()))),
    ];
    if let Value::Array(a) = leaf {
        m.push(("empty", Some(Value::Array(vec![]))));
        for (k, _) in a.iter().enumerate() {
            for (name, x) in [("NaN in", f64::NAN), ("inf in", f64::INFINITY), ("1e300 in", 1e300), ("0 in", 0.0)] {
                let mut b = a.clone();
                b[k] = Value::Float(x);
                m.push((name, Some(Value::Array(b))));
            }
        }
    }
    if let Value::String(_) = leaf {
        m.push(("empty", Some(Value::String(String::new()))));
    }
    m
}

#[test]
fn every_mutant_is_refused_by_name_or_renders_finite() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let cache = common::temp_dir("mutants");
    let (mut refused, mut rendered, mut accepted) = (0, 0, 0);
    // Every refusal is checked; of the accepted mutants every fourth is rendered (each needs
    // its own light precompute), all of them with PRTREF_MUTANTS=all.
    let stride = if std::env::var("PRTREF_MUTANTS").is_ok_and(|v| v == "all") { 1 } else { 4 };
    for name in ["bookshelf", "boxes", "branches", "demo"] {
        let path = models.join(format!("{name}.toml"));
        let doc: Value = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let mut paths = vec![];
        leaves(&doc, &mut vec![], &mut paths);
        for p in &paths {
            let original = at(&mut doc.clone(), p).clone();
            for (what, value) in mutations(&original) {
                let mut v = doc.clone();
                let (parent, key) = p.split_at(p.len() - 1);
                match (at(&mut v, parent), value) {
                    (Value::Table(t), None) => {
                        t.remove(&key[0]);
                    }
                    (Value::Table(t), Some(x)) => {
                        t.insert(key[0].clone(), x);
                    }
                    _ => unreachable!(),
                }
                let field = p.iter().filter(|k| k.parse::<usize>().is_err()).cloned().collect::<Vec<_>>();
                let case = format!("{name}.toml {} {what}", field.join("."));
                let text = toml::to_string(&v).unwrap();
                // The key or a table above it; for an object, more than the word "object".
                let named = |e: &str| field.iter().filter(|k| *k != "object").any(|k| e.contains(k.as_str()));
                let scene = toml::from_str::<SceneFile>(&text)
                    .map_err(|e| e.to_string())
                    .and_then(|f| Scene::from_file(f, &path, &models));
                let mut scene = match scene {
                    Err(e) => {
                        assert!(named(&e), "{case}: the message does not name the field: {e}");
                        refused += 1;
                        continue;
                    }
                    Ok(s) => s,
                };
                accepted += 1;
                if accepted % stride != 0 {
                    continue;
                }
                // A light precompute: this checks the pipeline's finiteness, not its accuracy.
                scene.settings.samples = scene.settings.samples.min(16);
                scene.settings.hemicube_res = scene.settings.hemicube_res.min(4);
                let (transfer, _) = render::load_or_precompute(&scene, &cache).unwrap();
                match Renderer::new(&scene, &transfer, 24, 16) {
                    Err(e) => {
                        assert!(named(&e), "{case}: the message does not name the field: {e}");
                        refused += 1;
                    }
                    Ok(r) => {
                        let fb = r.render(1).0;
                        let bad = fb.read_color().iter().flatten().filter(|c| !c.is_finite()).count();
                        assert_eq!(bad, 0, "{case}: accepted, but {bad} colour values are not finite");
                        rendered += 1;
                    }
                }
            }
        }
    }
    eprintln!("mutants: {refused} refused by name, {accepted} accepted, {rendered} of them rendered finite");
    assert!(refused > 100 && rendered > 10);
}
