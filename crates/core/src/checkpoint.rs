//! The serialised state of a solver ([`crate::Solver::save_state`]): a tag naming the method,
//! the particle count and the method's layout code, then the state, both in the postcard
//! format (compact binary, little-endian varints for integers, IEEE bits for floats, so a
//! restored float is the same bits). Decoding checks the tag against the solver it restores
//! into and that the bytes are consumed exactly, so the state of another method, specimen or
//! build layout is refused, named, rather than misread.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// What a serialised solver state belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StateTag {
    /// Method name ([`crate::Solver::method`]).
    pub method: String,
    /// Number of particles.
    pub particles: u64,
    /// Method-specific layout code of the state (e.g. the SIMD lane width of the DEM bond
    /// blocks), so a state of a build with another layout is refused.
    pub layout: u32,
}

/// Serialises `state` behind its tag.
pub fn encode<T: Serialize>(tag: &StateTag, state: &T) -> Result<Vec<u8>, String> {
    let mut out = postcard::to_stdvec(tag).map_err(|e| format!("state tag: {e}"))?;
    postcard::to_io(state, &mut out).map_err(|e| format!("{} state: {e}", tag.method))?;
    Ok(out)
}

/// Deserialises a state written by [`encode`] for a solver described by `expected`.
pub fn decode<T: DeserializeOwned>(expected: &StateTag, bytes: &[u8]) -> Result<T, String> {
    let (tag, rest): (StateTag, &[u8]) =
        postcard::take_from_bytes(bytes).map_err(|e| format!("solver state tag: {e}"))?;
    if tag.method != expected.method {
        return Err(format!(
            "the state is of method `{}`, the solver is `{}`",
            tag.method, expected.method
        ));
    }
    if tag.particles != expected.particles {
        return Err(format!(
            "the state has {} particles, the solver {}",
            tag.particles, expected.particles
        ));
    }
    if tag.layout != expected.layout {
        return Err(format!(
            "the {} state has layout {}, this build {} (a build for another CPU)",
            tag.method, tag.layout, expected.layout
        ));
    }
    let (state, rest): (T, &[u8]) = postcard::take_from_bytes(rest)
        .map_err(|e| format!("{} state is corrupt or of another version: {e}", tag.method))?;
    if !rest.is_empty() {
        return Err(format!(
            "{} state: {} bytes left over (another version)",
            tag.method,
            rest.len()
        ));
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let tag = StateTag {
            method: "dem".into(),
            particles: 3,
            layout: 16,
        };
        let v = vec![1.0f64, -0.0, f64::NAN, 1e-300];
        let b = encode(&tag, &v).unwrap();
        let back: Vec<f64> = decode(&tag, &b).unwrap();
        assert_eq!(
            back.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        let other = StateTag {
            method: "gpd".into(),
            ..tag.clone()
        };
        assert!(decode::<Vec<f64>>(&other, &b)
            .unwrap_err()
            .contains("`dem`"));
        let fewer = StateTag {
            particles: 2,
            ..tag.clone()
        };
        assert!(decode::<Vec<f64>>(&fewer, &b)
            .unwrap_err()
            .contains("3 particles"));
        assert!(decode::<Vec<f64>>(&tag, &b[..b.len() - 3]).is_err());
        assert!(decode::<(Vec<f64>, u8)>(&tag, &b).is_err());
        assert!(decode::<Vec<f32>>(&tag, &b).is_err());
    }
}
