//! Byte layouts of the payloads (docs/PROTOCOL.md §4): little-endian `f64` arrays and the
//! set-up mesh blob. Encoding copies bits exactly, so a value that crosses the wire is
//! bit-for-bit the value that was sent.

/// Largest state chunk one `GetState`/`SetState` message carries (4 MiB), so that a large
/// fluid state never needs one giant shared-memory segment.
pub const STATE_CHUNK_BYTES: usize = 4 << 20;

/// Why a payload does not have the layout its header announces.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CodecError {
    /// The payload length does not match what the header announces.
    #[error("{what}: expected {expected} bytes, got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A triangle names a node that does not exist.
    #[error("triangle {triangle} names node {node}, but the mesh has {node_count} nodes")]
    NodeIndex {
        triangle: usize,
        node: u32,
        node_count: u32,
    },
}

/// Appends `values` to `out` as little-endian `f64`.
pub fn encode_f64s(values: &[f64], out: &mut Vec<u8>) {
    out.reserve(values.len() * 8);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Reads exactly `out.len()` little-endian `f64` from `bytes`.
pub fn decode_f64s(what: &'static str, bytes: &[u8], out: &mut [f64]) -> Result<(), CodecError> {
    if bytes.len() != out.len() * 8 {
        return Err(CodecError::Length {
            what,
            expected: out.len() * 8,
            got: bytes.len(),
        });
    }
    for (v, chunk) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        *v = f64::from_le_bytes(b);
    }
    Ok(())
}

/// Appends the set-up mesh blob: `triangles` as `u32` triples, then `initial` (6 `f64` per
/// node: x, y, z, vx, vy, vz).
pub fn encode_mesh(triangles: &[[u32; 3]], initial: &[f64], out: &mut Vec<u8>) {
    out.reserve(triangles.len() * 12 + initial.len() * 8);
    for t in triangles {
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    encode_f64s(initial, out);
}

/// Reads a mesh blob of `triangle_count` triangles and `node_count` nodes, checking that
/// every triangle names existing nodes.
pub fn decode_mesh(
    bytes: &[u8],
    node_count: u32,
    triangle_count: u32,
) -> Result<(Vec<[u32; 3]>, Vec<f64>), CodecError> {
    let tri_bytes = triangle_count as usize * 12;
    let node_bytes = node_count as usize * 48;
    if bytes.len() != tri_bytes + node_bytes {
        return Err(CodecError::Length {
            what: "set-up mesh",
            expected: tri_bytes + node_bytes,
            got: bytes.len(),
        });
    }
    let mut triangles = Vec::with_capacity(triangle_count as usize);
    for (k, chunk) in bytes[..tri_bytes].chunks_exact(12).enumerate() {
        let mut t = [0u32; 3];
        for (i, c) in t.iter_mut().zip(chunk.chunks_exact(4)) {
            *i = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            if *i >= node_count {
                return Err(CodecError::NodeIndex {
                    triangle: k,
                    node: *i,
                    node_count,
                });
            }
        }
        triangles.push(t);
    }
    let mut initial = vec![0.0; node_count as usize * 6];
    decode_f64s("set-up node states", &bytes[tri_bytes..], &mut initial)?;
    Ok((triangles, initial))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f64_round_trip_is_bit_exact() {
        let values = [0.1, -0.0, f64::MIN_POSITIVE / 3.0, 1e300, f64::NAN];
        let mut bytes = Vec::new();
        encode_f64s(&values, &mut bytes);
        let mut back = [0.0; 5];
        decode_f64s("test", &bytes, &mut back).unwrap();
        for (a, b) in values.iter().zip(&back) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert!(decode_f64s("test", &bytes[1..], &mut back).is_err());
    }

    #[test]
    fn mesh_round_trip_and_bad_index() {
        let tris = [[0, 1, 2], [1, 3, 2]];
        let init: Vec<f64> = (0..24).map(|i| i as f64 * 0.5).collect();
        let mut bytes = Vec::new();
        encode_mesh(&tris, &init, &mut bytes);
        let (t, i) = decode_mesh(&bytes, 4, 2).unwrap();
        assert_eq!(t, tris);
        assert_eq!(i, init);
        let mut bad = Vec::new();
        encode_mesh(&[[0, 1, 4]], &init[..18], &mut bad);
        assert!(matches!(
            decode_mesh(&bad, 3, 1),
            Err(CodecError::NodeIndex { node: 4, .. })
        ));
    }
}
