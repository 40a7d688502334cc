//! The coefficient file (docs/formats.md): one object's per-vertex transfer with everything
//! needed to know what it is and whether it still matches its mesh, guarded by a checksum.
//! Written atomically; the loader refuses wrong magic or version, truncation, a bad checksum,
//! or a fingerprint that does not match the mesh, each with a message that says which.

use std::path::Path;

use sha2::{Digest, Sha256};

pub const MAGIC: &[u8; 8] = b"PRTREFC\0";
pub const VERSION: u32 = 1;
pub const HEADER_LEN: usize = 96;

/// How visibility was found, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    pub bands: u32,
    pub vertices: u64,
    pub samples: u64,
    pub seed: u64,
    /// 0 hemicube, 1 raycast, 2 unshadowed.
    pub visibility: u8,
    pub hemicube_res: u32,
    /// ε in world units.
    pub epsilon: f64,
    pub fingerprint: [u8; 32],
}

#[derive(Clone, Debug, PartialEq)]
pub struct CoeffFile {
    pub header: Header,
    /// vertices × bands² values, vertex-major.
    pub coeffs: Vec<f32>,
}

/// SHA-256 of the world-space positions and normals (f64, little-endian) and the object's
/// transform (16 f64, column-major): any change to the mesh, its normals or its placement
/// changes it.
pub fn fingerprint(positions: &[[f64; 3]], normals: &[[f64; 3]], transform: &glam::DMat4) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update((positions.len() as u64).to_le_bytes());
    for p in positions.iter().chain(normals) {
        for c in p {
            h.update(c.to_le_bytes());
        }
    }
    for c in transform.to_cols_array() {
        h.update(c.to_le_bytes());
    }
    h.finalize().into()
}

impl CoeffFile {
    pub fn to_bytes(&self) -> Vec<u8> {
        let h = &self.header;
        let mut out = Vec::with_capacity(HEADER_LEN + self.coeffs.len() * 4 + 32);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&h.bands.to_le_bytes());
        out.extend_from_slice(&h.vertices.to_le_bytes());
        out.extend_from_slice(&h.samples.to_le_bytes());
        out.extend_from_slice(&h.seed.to_le_bytes());
        out.push(h.visibility);
        out.extend_from_slice(&[0; 3]);
        out.extend_from_slice(&h.hemicube_res.to_le_bytes());
        out.extend_from_slice(&h.epsilon.to_le_bytes());
        out.extend_from_slice(&h.fingerprint);
        out.extend_from_slice(&((self.coeffs.len() * 4) as u64).to_le_bytes());
        debug_assert_eq!(out.len(), HEADER_LEN);
        for c in &self.coeffs {
            out.extend_from_slice(&c.to_le_bytes());
        }
        let sum: [u8; 32] = Sha256::digest(&out).into();
        out.extend_from_slice(&sum);
        out
    }

    pub fn write(&self, path: &Path) -> Result<(), String> {
        crate::io::write_atomic(path, &self.to_bytes())
    }

    /// Parses and checks a file's bytes; `what` names it in errors.
    pub fn from_bytes(b: &[u8], what: &str) -> Result<CoeffFile, String> {
        if b.len() < 8 || &b[..8] != MAGIC {
            return Err(format!("{what}: not a prtref coefficient file (wrong magic)"));
        }
        if b.len() < HEADER_LEN + 32 {
            return Err(format!("{what}: truncated ({} bytes, the header alone needs {})", b.len(), HEADER_LEN + 32));
        }
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
        let version = u32_at(8);
        if version != VERSION {
            return Err(format!("{what}: format version {version}, this prtref reads version {VERSION}"));
        }
        let header = Header {
            bands: u32_at(12),
            vertices: u64_at(16),
            samples: u64_at(24),
            seed: u64_at(32),
            visibility: b[40],
            hemicube_res: u32_at(44),
            epsilon: f64::from_le_bytes(b[48..56].try_into().expect("8 bytes")),
            fingerprint: b[56..88].try_into().expect("32 bytes"),
        };
        if !crate::prt::BANDS.contains(&(header.bands as usize)) {
            let (lo, hi) = (crate::prt::BANDS.start(), crate::prt::BANDS.end());
            return Err(format!("{what}: {} bands; a coefficient file has {lo}..={hi}", header.bands));
        }
        let payload = u64_at(88);
        let want = (header.vertices as u128) * (header.bands as u128).pow(2) * 4;
        if payload as u128 != want {
            return Err(format!(
                "{what}: header says {} payload bytes but {} vertices × {}² coefficients need {want}",
                payload, header.vertices, header.bands
            ));
        }
        let total = HEADER_LEN as u128 + want + 32;
        if (b.len() as u128) < total {
            return Err(format!("{what}: truncated ({} of {total} bytes)", b.len()));
        }
        if (b.len() as u128) > total {
            return Err(format!("{what}: {} bytes of trailing data", b.len() as u128 - total));
        }
        let end = b.len() - 32;
        let sum: [u8; 32] = Sha256::digest(&b[..end]).into();
        if sum[..] != b[end..] {
            return Err(format!("{what}: checksum mismatch (the file is corrupt)"));
        }
        if header.visibility > 2 {
            return Err(format!("{what}: unknown visibility method {}", header.visibility));
        }
        // Every header byte means one thing, so that a file reads back to its own bytes.
        if b[41..44] != [0, 0, 0] {
            return Err(format!("{what}: reserved header bytes 41..44 are not zero"));
        }
        let res = header.hemicube_res as usize;
        let res_ok = if header.visibility == 0 { crate::prt::check_hemicube_res(res).is_ok() } else { res == 0 };
        if !res_ok {
            return Err(format!(
                "{what}: hemi-cube resolution {} with visibility {} (an even 2..=4096 for the hemi-cube, else 0)",
                header.hemicube_res, header.visibility
            ));
        }
        if header.samples == 0 || !(header.epsilon.is_finite() && header.epsilon >= 0.0) {
            return Err(format!(
                "{what}: {} samples and ε = {} (at least one sample, ε finite and ≥ 0)",
                header.samples, header.epsilon
            ));
        }
        let coeffs: Vec<f32> =
            b[HEADER_LEN..end].chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
        // A checksum proves the bytes are the ones written, not that the writer was sound.
        if let Some(k) = coeffs.iter().position(|c| !c.is_finite()) {
            let n2 = (header.bands as usize).pow(2);
            return Err(format!("{what}: coefficient {} of vertex {} is {}", k % n2, k / n2, coeffs[k]));
        }
        Ok(CoeffFile { header, coeffs })
    }

    /// Reads a file and checks it belongs to a mesh with this fingerprint.
    pub fn load(path: &Path, expect_fingerprint: Option<&[u8; 32]>) -> Result<CoeffFile, String> {
        let what = path.display().to_string();
        let b = crate::io::read_bytes(path, crate::io::MAX_MESH_BYTES)?;
        let f = CoeffFile::from_bytes(&b, &what)?;
        if let Some(fp) = expect_fingerprint
            && &f.header.fingerprint != fp
        {
            return Err(format!(
                "{what}: fingerprint does not match the mesh (it was computed for other geometry, normals or transform)"
            ));
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> CoeffFile {
        CoeffFile {
            header: Header {
                bands: 2,
                vertices: 3,
                samples: 100,
                seed: 7,
                visibility: 0,
                hemicube_res: 32,
                epsilon: 1e-4,
                fingerprint: [9; 32],
            },
            coeffs: (0..12).map(|i| i as f32 * 0.5).collect(),
        }
    }

    #[test]
    fn round_trip() {
        let f = sample();
        let b = f.to_bytes();
        assert_eq!(b.len(), HEADER_LEN + 48 + 32);
        assert_eq!(CoeffFile::from_bytes(&b, "x").unwrap(), f);
    }

    #[test]
    fn every_corruption_is_refused() {
        let b = sample().to_bytes();
        let mut m = b.clone();
        m[0] = b'X';
        assert!(CoeffFile::from_bytes(&m, "x").unwrap_err().contains("magic"));
        let mut v = b.clone();
        v[8] = 9;
        assert!(CoeffFile::from_bytes(&v, "x").unwrap_err().contains("version"));
        assert!(CoeffFile::from_bytes(&b[..b.len() - 5], "x").unwrap_err().contains("truncated"));
        assert!(CoeffFile::from_bytes(&b[..50], "x").unwrap_err().contains("truncated"));
        let mut c = b.clone();
        c[HEADER_LEN + 3] ^= 1;
        assert!(CoeffFile::from_bytes(&c, "x").unwrap_err().contains("checksum"));
        let mut h = b.clone();
        h[16] = 4; // vertex count no longer matches the payload
        assert!(CoeffFile::from_bytes(&h, "x").unwrap_err().contains("payload"));
        let mut t = b.clone();
        t.push(0);
        assert!(CoeffFile::from_bytes(&t, "x").unwrap_err().contains("trailing"));
    }

    /// Headers with a sound checksum but unsound fields: reserved bytes set (found by the prt
    /// fuzz target: such a file read back to other bytes), a resolution that disagrees with the
    /// visibility, no samples, a NaN ε.
    #[test]
    fn sound_checksums_of_unsound_headers_are_refused() {
        let resummed = |mut b: Vec<u8>| {
            b.truncate(b.len() - 32);
            let sum: [u8; 32] = Sha256::digest(&b).into();
            b.extend_from_slice(&sum);
            b
        };
        let mut r = sample().to_bytes();
        r[42] = 225;
        assert!(CoeffFile::from_bytes(&resummed(r), "x").unwrap_err().contains("reserved"));
        for (visibility, res) in [(0, 0), (0, 7), (1, 32), (2, 64)] {
            let mut f = sample();
            f.header.visibility = visibility;
            f.header.hemicube_res = res;
            assert!(CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err().contains("hemi-cube resolution"));
        }
        let mut f = sample();
        f.header.samples = 0;
        assert!(CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err().contains("0 samples"));
        let mut f = sample();
        f.header.epsilon = f64::NAN;
        assert!(CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err().contains("ε = NaN"));
    }

    /// Files whose checksum is right but whose writer was not: no bands, too many, a NaN.
    #[test]
    fn sound_checksums_of_unsound_contents_are_refused() {
        let mut f = sample();
        f.coeffs[7] = f32::NAN;
        let e = CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err();
        assert!(e.contains("coefficient 3 of vertex 1 is NaN"), "{e}");
        let mut f = sample();
        f.header.bands = 0;
        f.header.vertices = 0;
        f.coeffs.clear();
        assert!(CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err().contains("0 bands"));
        let mut f = sample();
        f.header.bands = 33;
        f.header.vertices = 1;
        f.coeffs = vec![0.0; 33 * 33];
        assert!(CoeffFile::from_bytes(&f.to_bytes(), "x").unwrap_err().contains("33 bands"));
    }

    #[test]
    fn fingerprint_mismatch_is_refused() {
        let d = std::env::temp_dir().join(format!("prtref-coeffs-{}", std::process::id()));
        let p = d.join("a.prt");
        sample().write(&p).unwrap();
        assert!(CoeffFile::load(&p, Some(&[9; 32])).is_ok());
        assert!(CoeffFile::load(&p, Some(&[8; 32])).unwrap_err().contains("fingerprint"));
    }
}
