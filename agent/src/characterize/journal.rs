//! The campaign's journal: one JSON line per finished run, flushed, so that `--resume`
//! goes on after an interruption.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One journal line.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub(super) enum Entry {
    Trim {
        id: u32,
        run: usize,
        blocks: Vec<[f64; 3]>,
    },
    Maneuver {
        id: u32,
        run: usize,
        /// (T_p s, dx m, dy m, dpsi rad); None: did not settle within the limit.
        result: Option<[f64; 4]>,
    },
}

pub(super) fn journal_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".journal");
    PathBuf::from(p)
}

/// The journal's finished runs; a last line cut short by a crash is dropped with a word.
pub(super) fn read_journal(path: &Path) -> Result<Vec<Entry>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<Entry>(l) {
            Ok(e) => out.push(e),
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {
                eprintln!(
                    "ma-agent: {}: ignoring its last line, cut short",
                    path.display()
                );
            }
            Err(e) => bail!("{}: line {}: {e}", path.display(), i + 1),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_journal_cut_short_keeps_its_whole_lines() {
        let dir = std::env::temp_dir().join(format!("ma-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("lib.toml.journal");
        std::fs::write(
            &p,
            "{\"kind\":\"trim\",\"id\":1,\"run\":0,\"blocks\":[[0.0,0.0,0.0]]}\n{\"kind\":\"man",
        )
        .unwrap();
        let got = read_journal(&p).unwrap();
        assert_eq!(got.len(), 1);
        std::fs::write(
            &p,
            "garbage\n{\"kind\":\"trim\",\"id\":1,\"run\":0,\"blocks\":[]}\n",
        )
        .unwrap();
        let e = read_journal(&p).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
