//! When each claim was fixed, from git: a claim decided after its runs were in could have been
//! worded to fit them, so the report says, per claim, which came first.
//!
//! - **The claim's commit**: of the lines of its `[[claim]]` block that decide it (all but
//!   `text`, `paper`, comments and blank lines), the one committed last (`git blame`). Rewording
//!   the sentence or the quote keeps the date; changing a group, the metric or a bound moves it.
//! - **A run's commit**: the commit that first added its `runs/<id>/done.json` (`git log
//!   --diff-filter=A`), the first time its result could be seen in the repository.
//! - **Fixed before its runs** when every committed run of its groups came in a commit that
//!   descends from the claim's and is not it (`git rev-list --ancestry-path`); otherwise "after
//!   k of n runs". A claim whose deciding lines are not committed says so.
//!
//! Outside a git checkout (or without git) every entry is "unknown (no git history)".

use super::{Against, Checked, Group};
use crate::study::Study;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// One entry per claim of `checked` (in order), as the report's "fixed" column writes it.
pub fn fixed(study: &Study, checked: &[Checked]) -> Vec<String> {
    let unknown = || vec!["unknown (no git history)".to_string(); checked.len()];
    let Some(lines) = blame(&study.file) else {
        return unknown();
    };
    let Ok(text) = std::fs::read_to_string(&study.file) else {
        return unknown();
    };
    let blocks = deciding_lines(&text);
    if blocks.len() != checked.len() {
        return unknown();
    }
    let mut added: HashMap<PathBuf, HashMap<String, String>> = HashMap::new();
    let here = study.file.parent().unwrap_or(Path::new("."));
    checked
        .iter()
        .zip(&blocks)
        .map(|(c, block)| {
            let Some(commit) = block
                .iter()
                .filter_map(|&l| lines.get(l))
                .max_by_key(|b| b.time)
                .map(|b| b.commit.clone())
            else {
                return "unknown (no deciding line)".into();
            };
            if commit.bytes().all(|b| b == b'0') {
                return "not committed".into();
            }
            let short = &commit[..commit.len().min(7)];
            let mut groups = vec![&c.claim.a];
            if let Against::Group(g) = &c.claim.against {
                groups.push(g);
            }
            let mut runs = Vec::new();
            for g in groups {
                match run_commits(study, g, &mut added) {
                    Some(r) => runs.extend(r),
                    None => return "unknown (no git history)".into(),
                }
            }
            let committed: Vec<&String> = runs.iter().flatten().collect();
            if committed.is_empty() {
                return format!("before its runs ({short}; none committed yet)");
            }
            let Some(later) = descendants(here, &commit) else {
                return "unknown (no git history)".into();
            };
            let early = committed.iter().filter(|r| !later.contains(**r)).count();
            if early == 0 {
                format!("before its runs ({short})")
            } else {
                format!("after {early} of {} runs ({short})", committed.len())
            }
        })
        .collect()
}

/// A line's last commit and its committer time.
struct Blamed {
    commit: String,
    time: i64,
}

/// `git blame --porcelain` of `file`: index = line number − 1.
fn blame(file: &Path) -> Option<Vec<Blamed>> {
    let dir = file.parent()?;
    let out = git(
        dir,
        &["blame", "--porcelain", "--", file.file_name()?.to_str()?],
    )?;
    let mut times: HashMap<String, i64> = HashMap::new();
    let mut lines: Vec<(usize, String)> = Vec::new();
    let mut current = String::new();
    for l in out.lines() {
        let mut parts = l.split(' ');
        let first = parts.next().unwrap_or("");
        if first.len() == 40 && first.bytes().all(|b| b.is_ascii_hexdigit()) {
            current = first.to_string();
            let final_line: usize = parts.nth(1)?.parse().ok()?;
            lines.push((final_line, current.clone()));
        } else if let Some(t) = l.strip_prefix("committer-time ") {
            times.insert(current.clone(), t.trim().parse().ok()?);
        }
    }
    let mut out: Vec<Blamed> = Vec::with_capacity(lines.len());
    lines.sort_by_key(|l| l.0);
    for (_, commit) in lines {
        // Uncommitted lines carry the current time: they are the latest.
        let time = times.get(&commit).copied().unwrap_or(i64::MAX);
        out.push(Blamed { commit, time });
    }
    Some(out)
}

/// For each `[[claim]]` block of a study file, the 0-based indices of its deciding lines.
fn deciding_lines(text: &str) -> Vec<Vec<usize>> {
    let mut blocks: Vec<Vec<usize>> = Vec::new();
    let mut inside = false;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            inside = t == "[[claim]]";
            if inside {
                blocks.push(Vec::new());
            }
            continue;
        }
        if !inside || t.is_empty() || t.starts_with('#') {
            continue;
        }
        let key = t.split('=').next().unwrap_or("").trim();
        if key != "text" && key != "paper" {
            if let Some(b) = blocks.last_mut() {
                b.push(i);
            }
        }
    }
    blocks
}

/// The commit that first added `done.json`, per run of `g` (`None` inside when not committed);
/// `None` when git cannot answer. `cache` holds each study directory's log.
fn run_commits(
    study: &Study,
    g: &Group,
    cache: &mut HashMap<PathBuf, HashMap<String, String>>,
) -> Option<Vec<Option<String>>> {
    let other;
    let s = match &g.study {
        Some(p) => {
            other = Study::load(p, None).ok()?;
            &other
        }
        None => study,
    };
    if !cache.contains_key(&s.dir) {
        cache.insert(s.dir.clone(), first_adds(&s.dir)?);
    }
    let log = &cache[&s.dir];
    let runs = s.select(&g.filter).ok()?;
    Some(
        runs.iter()
            .map(|r| log.get(&format!("runs/{}/done.json", r.id)).cloned())
            .collect(),
    )
}

/// Path (relative to `dir`) → the commit that first added it, for every `done.json` under
/// `dir/runs`.
fn first_adds(dir: &Path) -> Option<HashMap<String, String>> {
    if !dir.is_dir() {
        return Some(HashMap::new());
    }
    let out = git(
        dir,
        &[
            "log",
            "--diff-filter=A",
            "--format=@%H",
            "--name-only",
            "--relative",
            "--",
            "runs",
        ],
    )?;
    let mut map = HashMap::new();
    let mut commit = String::new();
    // Newest first: the last commit seen for a path is the one that first added it.
    for l in out.lines() {
        if let Some(c) = l.strip_prefix('@') {
            commit = c.to_string();
        } else if l.ends_with("/done.json") {
            map.insert(l.to_string(), commit.clone());
        }
    }
    Some(map)
}

/// The commits of HEAD's history that descend from `commit` (it excluded).
fn descendants(dir: &Path, commit: &str) -> Option<HashSet<String>> {
    let range = format!("{commit}..HEAD");
    let out = git(dir, &["rev-list", "--ancestry-path", &range])?;
    Some(out.lines().map(str::to_string).collect())
}

/// `git -C dir ARGS`'s standard output, `None` on any failure.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deciding_lines_leave_out_the_wording() {
        let text = "name = \"x\"\n[[claim]]\ntext = \"t\"\npaper = \"p\"\n# why\na = { x = 1 }\n\n\
                    b = { x = 2 }\n[[eval]]\nnoise = \"additive\"\n[[claim]]\ntext = \"u\"\nabove = 0.5\n";
        assert_eq!(deciding_lines(text), vec![vec![5, 7], vec![12]]);
    }
}
