//! The transfer cache: each object's coefficients loaded from NAME.prt where the file matches
//! its mesh (fingerprint) and the precompute's settings (samples, bands, seed), else all of
//! them precomputed again and written there (atomically, coeffs.rs).

use std::path::Path;

use super::{Object, Options, TransferKind, coeffs, precompute};

/// Per object (in the given order): its transfer coefficients, bands² per vertex, where it
/// receives transfer.
pub type Transfer = Vec<Option<Vec<f32>>>;

/// Loads each object's transfer (those whose `transfer` is not `none`) from `cache`,
/// recomputing all of them when any is missing or no longer matches. Returns the coefficients
/// and a line saying what happened.
pub fn load_or_precompute(objects: &[Object], opts: &Options, cache: &Path) -> Result<(Transfer, String), String> {
    let mut out: Transfer = vec![None; objects.len()];
    let mut stale = vec![];
    for (i, o) in objects.iter().enumerate().filter(|(_, o)| o.transfer != TransferKind::None) {
        let path = cache.join(format!("{}.prt", o.name));
        if !path.exists() {
            stale.push(format!("no cached transfer yet for {}", o.name));
            continue;
        }
        let fp = coeffs::fingerprint(o.positions, o.normals, o.transform);
        match coeffs::CoeffFile::load(&path, Some(&fp)) {
            Ok(f)
                if f.header.bands as usize == opts.bands
                    && f.header.samples as usize == opts.samples
                    && f.header.seed == opts.seed =>
            {
                out[i] = Some(f.coeffs)
            }
            Ok(_) => stale.push(format!("{}: other precompute settings", path.display())),
            Err(e) => stale.push(e),
        }
    }
    if stale.is_empty() {
        return Ok((out, format!("transfer loaded from {}", cache.display())));
    }
    let (results, t, _) = precompute(objects, opts, &|| {})?;
    for r in results {
        r.file.write(&cache.join(format!("{}.prt", objects[r.object].name)))?;
        out[r.object] = Some(r.file.coeffs);
    }
    Ok((
        out,
        format!("transfer precomputed in {:.2} s ({}), cached in {}", t.transfer, stale.join("; "), cache.display()),
    ))
}
