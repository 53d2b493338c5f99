//! The error of a study file's key, shared by the file's resolution and the drops' region
//! (a leaf below both).

use crate::error::Error;

/// A study error: the key of the study file and what is wrong with it.
pub(crate) fn invalid(key: impl Into<String>, value: impl ToString, allowed: &str) -> Error {
    Error::InvalidParameter {
        name: format!("study: {}", key.into()),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}
