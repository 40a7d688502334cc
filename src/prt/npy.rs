//! NumPy `.npy` files (format version 1.0): little-endian f32 or u32 arrays with a shape, for
//! Python and other engines (`prtref precompute --npy DIR`). Written atomically.

use std::path::Path;

fn header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_s = if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_s}, }}");
    // Magic (6) + version (2) + length (2) + dict + '\n' is padded to a multiple of 64.
    let total = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(total.div_ceil(64) * 64 - total));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), String> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "shape does not match data");
    let mut out = header("<f4", shape);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    crate::io::write_atomic(path, &out)
}

pub fn write_u32(path: &Path, shape: &[usize], data: &[u32]) -> Result<(), String> {
    assert_eq!(shape.iter().product::<usize>(), data.len(), "shape does not match data");
    let mut out = header("<u4", shape);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    crate::io::write_atomic(path, &out)
}

/// Reads a little-endian C-order `.npy` of `<f4` or `<u4` (what `write_*` produce): its shape and
/// raw 32-bit words.
fn read_words(path: &Path, descr: &str) -> Result<(Vec<usize>, Vec<[u8; 4]>), String> {
    let what = path.display();
    let b = crate::io::read_bytes(path, crate::io::MAX_MESH_BYTES)?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" || b[6] != 1 {
        return Err(format!("{what}: not a version-1 .npy file"));
    }
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(b.get(10..10 + hl).ok_or_else(|| format!("{what}: truncated header"))?)
        .map_err(|_| format!("{what}: header is not text"))?;
    if !header.contains(&format!("'descr': '{descr}'")) || !header.contains("'fortran_order': False") {
        return Err(format!("{what}: expected a C-order {descr} array"));
    }
    let open = header.find("'shape': (").ok_or_else(|| format!("{what}: no shape"))? + 10;
    let close = header[open..].find(')').ok_or_else(|| format!("{what}: bad shape"))? + open;
    let shape: Vec<usize> = header[open..close]
        .split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| t.trim().parse().map_err(|_| format!("{what}: bad shape")))
        .collect::<Result<_, _>>()?;
    let n: usize = shape.iter().product();
    let data = &b[10 + hl..];
    if data.len() != 4 * n {
        return Err(format!("{what}: {} data bytes for shape {shape:?}", data.len()));
    }
    Ok((shape, data.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()))
}

pub fn read_f32(path: &Path) -> Result<(Vec<usize>, Vec<f32>), String> {
    let (s, w) = read_words(path, "<f4")?;
    Ok((s, w.into_iter().map(f32::from_le_bytes).collect()))
}

pub fn read_u32(path: &Path) -> Result<(Vec<usize>, Vec<u32>), String> {
    let (s, w) = read_words(path, "<u4")?;
    Ok((s, w.into_iter().map(u32::from_le_bytes).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_parsable() {
        let h = header("<f4", &[5, 3]);
        assert_eq!(h.len() % 64, 0);
        let text = std::str::from_utf8(&h[10..]).unwrap();
        assert!(text.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (5, 3), }"));
        assert!(text.ends_with('\n'));
        assert_eq!(u16::from_le_bytes([h[8], h[9]]) as usize, h.len() - 10);
    }

    #[test]
    fn round_trip_and_refusals() {
        let d = std::env::temp_dir().join(format!("prtref-npy-{}", std::process::id()));
        let (f, u) = (d.join("a.npy"), d.join("b.npy"));
        write_f32(&f, &[2, 3], &[1.0, 2.5, -3.0, 0.0, 1e-30, 7.0]).unwrap();
        write_u32(&u, &[4], &[1, 2, 3, 4_000_000_000]).unwrap();
        assert_eq!(read_f32(&f).unwrap(), (vec![2, 3], vec![1.0, 2.5, -3.0, 0.0, 1e-30, 7.0]));
        assert_eq!(read_u32(&u).unwrap(), (vec![4], vec![1, 2, 3, 4_000_000_000]));
        assert!(read_u32(&f).unwrap_err().contains("<u4"));
        let mut b = std::fs::read(&f).unwrap();
        b.pop();
        std::fs::write(&f, &b).unwrap();
        assert!(read_f32(&f).unwrap_err().contains("data bytes"));
    }
}
