//! The repository stands on its own: no file cites a document that a clone does not have (the
//! project brief's design notes and method digest live outside it; what the code needs from them
//! is in docs/method.md).

use std::path::Path;

fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                walk(&path, out);
            }
        } else if [".rs", ".md", ".toml", ".sh", ".py", ".h"]
            .iter()
            .any(|e| name.ends_with(e))
        {
            out.push(path);
        }
    }
}

#[test]
fn no_file_cites_a_document_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut files = Vec::new();
    walk(root, &mut files);
    assert!(files.len() > 50, "found only {} files", files.len());
    // Spelt in pieces, so this file does not match itself.
    let absent = [
        ["DESIGN", ".md"].concat(),
        ["NOTES", ".md"].concat(),
        ["METHOD", ".md"].concat(),
        ["../", "shared/"].concat(),
    ];
    let mut hits = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_default();
        // The parent folder's `shared/`, cited from a folder below the root (docs/ linking to
        // the `shared` crate), stays inside the repository; from the root it would leave it.
        let dir = f.parent().unwrap();
        let inside = dir != root && dir.join("..").join("shared").join("Cargo.toml").exists();
        for (n, line) in text.lines().enumerate() {
            if let Some(a) = absent
                .iter()
                .find(|a| line.contains(a.as_str()) && !(inside && a.as_str() == absent[3]))
            {
                hits.push(format!("{}:{}: cites {a}", f.display(), n + 1));
            }
        }
    }
    assert!(hits.is_empty(), "{}", hits.join("\n"));
}

/// `.ci/run` runs what README.md says CI checks, and its last command is the README's test
/// command, so the two cannot drift apart.
#[test]
fn ci_runs_what_the_readme_documents() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let ci = std::fs::read_to_string(root.join(".ci/run")).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let commands: Vec<&str> = ci
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("cargo ") || l.starts_with("RUSTDOCFLAGS="))
        .collect();
    for needed in [
        "cargo fmt --check",
        "cargo clippy --workspace --all-targets -- -D warnings",
        "cargo clippy --workspace --all-targets --features fluid/gpu -- -D warnings",
        "RUSTDOCFLAGS=\"-D warnings\" cargo doc --workspace --no-deps --features fluid/gpu",
    ] {
        assert!(commands.contains(&needed), ".ci/run lacks `{needed}`");
    }
    let section = readme
        .split("What CI checks")
        .nth(1)
        .expect("README.md has a 'What CI checks' paragraph");
    let section = section.split("\n\n").next().unwrap().replace('\n', " ");
    for c in &commands[..commands.len() - 1] {
        assert!(section.contains(c), "README's 'What CI checks' omits `{c}`");
    }
    // The README's documented test command: the first `cargo test` line of a sh block.
    let test_command = readme
        .lines()
        .find(|l| l.starts_with("cargo test"))
        .expect("README.md documents a test command");
    assert_eq!(
        commands.last().copied(),
        Some(test_command),
        ".ci/run must end with the README's test command"
    );
}

/// Every relative link of README.md and docs/*.md names a file or folder of the repository,
/// so docs/ARCHITECTURE.md's links to the code cannot silently go stale when a file moves.
#[test]
fn relative_links_of_the_docs_resolve() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut pages = vec![root.join("README.md")];
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            pages.push(path);
        }
    }
    assert!(pages.iter().any(|p| p.ends_with("docs/ARCHITECTURE.md")));
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for link in text.split("](").skip(1) {
            let target = link.split(')').next().unwrap();
            let target = target.split('#').next().unwrap();
            if target.is_empty() || target.contains("://") || target.contains(' ') {
                continue;
            }
            checked += 1;
            if !page.parent().unwrap().join(target).exists() {
                broken.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(checked > 20, "only {checked} links found");
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}
