//! Raw little-endian f64 files: how the supervisor hands a cycle's target, true force and sensor
//! noise levels to the pipeline processes without rounding (RPC-III stores 32-bit floats).

use std::io::Write as _;
use std::path::Path;

/// Writes `values` as consecutive little-endian f64, atomically (temporary file, then rename).
pub fn write_f64_file(path: &Path, values: &[f64]) -> std::io::Result<()> {
    let tmp = path.with_extension("f64.tmp");
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        for v in values {
            f.write_all(&v.to_le_bytes())?;
        }
        f.flush()?;
    }
    std::fs::rename(&tmp, path)
}

/// Reads a file written by [`write_f64_file`]; a length that is not a whole number of values is
/// `InvalidData`.
pub fn read_f64_file(path: &Path) -> std::io::Result<Vec<f64>> {
    let bytes = std::fs::read(path)?;
    if !bytes.len().is_multiple_of(8) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{} bytes is not a whole number of f64 values", bytes.len()),
        ));
    }
    Ok(bytes.chunks_exact(8).map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]])).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_and_odd_lengths_are_refused() {
        let dir = std::env::temp_dir().join(format!("rigloop-raw-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.f64");
        let v = [0.1, -0.0, f64::MIN_POSITIVE, 1e300, f64::NAN];
        write_f64_file(&p, &v).unwrap();
        let back = read_f64_file(&p).unwrap();
        assert_eq!(v.map(f64::to_bits).to_vec(), back.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        std::fs::write(&p, [0u8; 12]).unwrap();
        assert_eq!(read_f64_file(&p).unwrap_err().kind(), std::io::ErrorKind::InvalidData);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
