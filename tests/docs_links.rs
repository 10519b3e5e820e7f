//! The README is the front page and `docs/*.md` the pages behind it (issue
//! 15): every relative link of theirs (`](path)`, `](path#anchor)`, images
//! and reference definitions alike) resolves to a file of the repository,
//! every `#anchor` into a markdown page names one of its headings by
//! GitHub's slug rules, every page in `docs/` is linked from the README, and
//! the README stays within 350 lines. Links inside code (fenced blocks and
//! backtick spans) are text, not links, and are skipped, as GitHub renders
//! them.

use std::collections::{HashMap, HashSet};
use std::fs;
use std::path::{Component, Path, PathBuf};

const README_MAX_LINES: usize = 350;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The README and every markdown page of `docs/`, sorted.
fn pages(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = fs::read_dir(root.join("docs"))
        .expect("docs/ is readable")
        .map(|e| e.expect("a docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    out.extend(docs);
    out
}

/// The lines that GitHub renders as markdown text: fenced code blocks
/// (``` or ~~~) are blanked, so neither their `#` lines count as headings
/// nor their `](...)` as links. Line numbers are kept (1-based).
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut fence: Option<&str> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        match fence {
            Some(f) => {
                if trimmed.starts_with(f) {
                    fence = None;
                }
            }
            None => {
                if trimmed.starts_with("```") {
                    fence = Some("```");
                } else if trimmed.starts_with("~~~") {
                    fence = Some("~~~");
                } else {
                    out.push((i + 1, line));
                }
            }
        }
    }
    out
}

/// `line` without its backtick code spans (a span's text is never a link).
fn without_code_spans(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(start) = rest.find('`') {
        out.push_str(&rest[..start]);
        let ticks = rest[start..].chars().take_while(|&c| c == '`').count();
        let after = &rest[start + ticks..];
        let closing = "`".repeat(ticks);
        match after.find(&closing) {
            Some(end) => rest = &after[end + ticks..],
            None => {
                // An unclosed run of backticks is literal text.
                out.push_str(&rest[start..start + ticks]);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// GitHub's anchor for a heading: lowercase, every character that is not a
/// letter, a digit, a space, '-' or '_' dropped, spaces to '-'. Inline code
/// and emphasis markers are punctuation and vanish the same way.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a page's headings (ATX `#` headings), with GitHub's
/// `-1`, `-2`, ... suffixes for repeated ones.
fn anchors(text: &str) -> HashSet<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = HashSet::new();
    for (_, line) in prose_lines(text) {
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if hashes == 0 || hashes > 6 || !line[hashes..].starts_with(' ') {
            continue;
        }
        let title = line[hashes..].trim().trim_end_matches('#').trim();
        let base = slug(title);
        let n = seen.entry(base.clone()).or_insert(0);
        out.insert(if *n == 0 {
            base.clone()
        } else {
            format!("{base}-{n}")
        });
        *n += 1;
    }
    out
}

/// Every link target of a page's prose, with its line: inline links and
/// images `[text](target "title")` and reference definitions `[id]: target`.
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in prose_lines(text) {
        let line = without_code_spans(line);
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            if let Some(close) = trimmed.find("]:") {
                if let Some(target) = trimmed[close + 2..].split_whitespace().next() {
                    out.push((n, target.trim_matches(['<', '>']).to_string()));
                }
                continue;
            }
        }
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let end = after.find(')').unwrap_or(after.len());
            let inner = after[..end].trim();
            let target = inner.split_whitespace().next().unwrap_or("");
            out.push((n, target.trim_matches(['<', '>']).to_string()));
            rest = &after[end..];
        }
    }
    out
}

/// `base/rel` with `.` and `..` resolved; None if it climbs above `root`.
fn resolve(root: &Path, base: &Path, rel: &str) -> Option<PathBuf> {
    let mut parts: Vec<Component> = Vec::new();
    let joined = base.join(rel);
    for c in joined.strip_prefix(root).ok()?.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                parts.pop()?;
            }
            c => parts.push(c),
        }
    }
    Some(parts.iter().fold(root.to_path_buf(), |p, c| p.join(c)))
}

/// What is wrong with the links of `page` (under `root`), one line each.
fn broken_links(root: &Path, page: &Path) -> Vec<String> {
    let text = fs::read_to_string(page).expect("page is readable");
    let name = page
        .strip_prefix(root)
        .unwrap_or(page)
        .display()
        .to_string();
    let mut problems = Vec::new();
    for (line, target) in links(&text) {
        let at = format!("{name}:{line}: ]({target})");
        if target.is_empty() {
            problems.push(format!("{at}: empty link"));
            continue;
        }
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let file = if path.is_empty() {
            page.to_path_buf()
        } else if path.starts_with('/') {
            problems.push(format!(
                "{at}: absolute path (GitHub resolves it against the host)"
            ));
            continue;
        } else {
            match resolve(root, page.parent().expect("a page has a folder"), path) {
                Some(f) => f,
                None => {
                    problems.push(format!("{at}: leaves the repository"));
                    continue;
                }
            }
        };
        if !file.exists() {
            problems.push(format!("{at}: no such file {}", file.display()));
            continue;
        }
        if let Some(anchor) = anchor {
            if file.extension().is_some_and(|e| e == "md") {
                let heads = anchors(&fs::read_to_string(&file).expect("target is readable"));
                if !heads.contains(anchor) {
                    problems.push(format!(
                        "{at}: no heading with anchor #{anchor} in {}",
                        file.strip_prefix(root).unwrap_or(&file).display()
                    ));
                }
            }
        }
    }
    problems
}

#[test]
fn every_relative_link_resolves_and_every_anchor_is_a_heading() {
    let root = root();
    let pages = pages(&root);
    assert!(pages.len() > 1, "docs/ has pages");
    let problems: Vec<String> = pages.iter().flat_map(|p| broken_links(&root, p)).collect();
    assert!(
        problems.is_empty(),
        "broken links:\n{}",
        problems.join("\n")
    );
}

#[test]
fn every_docs_page_is_linked_from_the_readme() {
    let root = root();
    let readme = fs::read_to_string(root.join("README.md")).expect("README.md");
    let linked: HashSet<PathBuf> = links(&readme)
        .into_iter()
        .filter_map(|(_, t)| {
            let path = t.split('#').next().unwrap_or("").to_string();
            resolve(&root, &root, &path)
        })
        .collect();
    let unlinked: Vec<String> = pages(&root)
        .into_iter()
        .skip(1)
        .filter(|p| !linked.contains(p))
        .map(|p| p.strip_prefix(&root).unwrap().display().to_string())
        .collect();
    assert!(
        unlinked.is_empty(),
        "docs pages the README does not link to: {unlinked:?}"
    );
}

#[test]
fn readme_is_a_front_page() {
    let readme = fs::read_to_string(root().join("README.md")).expect("README.md");
    let lines = readme.lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines, more than {README_MAX_LINES}: move detail into docs/"
    );
    // The CI hook and a new user both rely on the two commands being there.
    for command in [
        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST cargo run --release --bin bfp_force_node -- --demo",
        "./scripts/test.sh",
    ] {
        assert!(readme.contains(command), "README.md lacks `{command}`");
    }
}

#[test]
fn every_docs_page_opens_with_a_title_and_a_paragraph() {
    let root = root();
    for page in pages(&root).into_iter().skip(1) {
        let text = fs::read_to_string(&page).expect("page is readable");
        let name = page.strip_prefix(&root).unwrap().display().to_string();
        let mut blocks = text.split("\n\n").map(str::trim).filter(|b| !b.is_empty());
        let title = blocks.next().unwrap_or("");
        assert!(
            title.starts_with("# ") && !title.contains('\n'),
            "{name} does not open with a `# ` title"
        );
        let first = blocks.next().unwrap_or("");
        let is_paragraph = !first.is_empty()
            && !["#", "|", "```", "~~~", "- ", "* ", "1. ", "!["]
                .iter()
                .any(|m| first.starts_with(m));
        assert!(
            is_paragraph,
            "{name}: the title is not followed by a paragraph saying what the page answers"
        );
    }
}

#[test]
fn slugs_follow_githubs_rules() {
    for (heading, anchor) in [
        (
            "The input a BFP lab has: the bead deflection",
            "the-input-a-bfp-lab-has-the-bead-deflection",
        ),
        ("The `bfp` command line", "the-bfp-command-line"),
        ("Re-analysis: `bfp analyze`", "re-analysis-bfp-analyze"),
        (
            "A first picture, and Foxglove",
            "a-first-picture-and-foxglove",
        ),
        (
            "Speed against accuracy: the tiers",
            "speed-against-accuracy-the-tiers",
        ),
        ("src_dir and  two spaces", "src_dir-and--two-spaces"),
        ("What is tested?", "what-is-tested"),
    ] {
        assert_eq!(slug(heading), anchor, "{heading}");
    }
    let heads = anchors("# A\n\n## Parameters\n\n```sh\n# not a heading\n```\n\n### Parameters\n");
    let want: HashSet<String> = ["a", "parameters", "parameters-1"].map(String::from).into();
    assert_eq!(heads, want);
}

/// The checker itself: a page with one good and three bad links (missing
/// file, missing anchor, a path out of the repository) and links inside
/// code, which must be ignored.
#[test]
fn the_checker_reports_each_broken_link_and_ignores_code() {
    let dir = std::env::temp_dir().join(format!("bfp-docs-links-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(dir.join("docs")).unwrap();
    fs::write(dir.join("docs/b.md"), "# B\n\n## Some heading\n").unwrap();
    fs::write(
        dir.join("docs/a.md"),
        "# A\n\nSee [b](b.md#some-heading), [gone](c.md), [anchor](b.md#nothing),\n\
         [out](../../x.md) and `[code](nowhere.md)`.\n\n```\n[fenced](nowhere.md)\n```\n",
    )
    .unwrap();
    let problems = broken_links(&dir, &dir.join("docs/a.md"));
    let _ = fs::remove_dir_all(&dir);
    assert_eq!(problems.len(), 3, "{problems:#?}");
    assert!(problems[0].contains("](c.md)") && problems[0].contains("no such file"));
    assert!(problems[1].contains("#nothing"));
    assert!(problems[2].contains("leaves the repository"));
}
