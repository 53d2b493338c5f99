//! A share of a study's solves (`--shard i/n`): which solves it owns and how its files are
//! named (a leaf: the results record it, `merge` puts the shares back together).

use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Share `index` of `count` (1-based: `1/3`, `2/3`, `3/3`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which share, 1 to `count`.
    pub index: usize,
    /// How many shares.
    pub count: usize,
}

impl Shard {
    /// True if the solve of index `unit` belongs to this share (round robin over the
    /// study's order, so every share gets points of every part of the grid).
    pub fn owns(&self, unit: usize) -> bool {
        unit % self.count == self.index - 1
    }
}

impl FromStr for Shard {
    type Err = Error;

    fn from_str(text: &str) -> Result<Shard> {
        let bad = || Error::InvalidParameter {
            name: "--shard".into(),
            value: text.to_string(),
            allowed: "i/n with 1 <= i <= n, e.g. 1/3 (Kubernetes' 0-based \
                      JOB_COMPLETION_INDEX is i - 1)"
                .into(),
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The suffix of this share's files, `shard-<i>-of-<n>`: shards may share one output
    /// directory (a volume every machine mounts) without overwriting each other.
    pub fn suffix(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}
