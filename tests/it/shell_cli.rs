//! `completions` and `man` through the real binary: the bash script is valid bash and completes
//! a subcommand, the other shells' scripts name the commands, and the manual pages are roff
//! with one page per command that documents its flags.

use crate::common::{stderr, stdout, Workdir};
use std::process::Command;

#[test]
fn bash_completion_is_valid_and_completes_subcommands() {
    let w = Workdir::new();
    let o = w.run(&["completions", "bash"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = w.write("mlcp-audit.bash", &o.stdout);
    let syntax = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .output()
        .unwrap();
    assert!(syntax.status.success(), "{}", stderr(&syntax));
    // Complete `mlcp-audit sc` as bash would call the function.
    let complete = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "source '{}'; COMP_WORDS=(mlcp-audit sc); COMP_CWORD=1; \
             _mlcp__audit mlcp-audit sc mlcp-audit; echo \"${{COMPREPLY[@]}}\"",
            script.display()
        ))
        .output()
        .unwrap();
    assert!(complete.status.success(), "{}", stderr(&complete));
    assert_eq!(stdout(&complete).trim(), "scan");
    let flags = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "source '{}'; COMP_WORDS=(mlcp-audit scan --model-o); COMP_CWORD=2; \
             _mlcp__audit mlcp-audit --model-o scan; echo \"${{COMPREPLY[@]}}\"",
            script.display()
        ))
        .output()
        .unwrap();
    assert_eq!(stdout(&flags).trim(), "--model-only", "{}", stderr(&flags));
}

#[test]
fn every_shell_gets_a_script_and_an_unknown_shell_is_a_usage_error() {
    let w = Workdir::new();
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        let o = w.run(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        let s = stdout(&o);
        for cmd in ["scan", "report", "query", "sql"] {
            assert!(s.contains(cmd), "{shell} script lacks {cmd}");
        }
    }
    let o = w.run(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("tcsh"), "{}", stderr(&o));
}

#[test]
fn man_pages_cover_every_command() {
    let w = Workdir::new();
    let o = w.run(&["man"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let top = stdout(&o);
    assert!(top.contains(".TH mlcp-audit 1"), "{top}");
    assert!(top.contains("scan"), "{top}");
    let o = w.run(&["-q", "man", "--out", "man"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for cmd in [
        "scan", "report", "query", "sql", "inspect", "convert", "train", "eval",
    ] {
        let page = std::fs::read_to_string(w.path(&format!("man/mlcp-audit-{cmd}.1")))
            .unwrap_or_else(|e| panic!("mlcp-audit-{cmd}.1: {e}"));
        assert!(page.contains(&format!(".TH mlcp-audit-{cmd} 1")), "{cmd}");
    }
    let scan = std::fs::read_to_string(w.path("man/mlcp-audit-scan.1")).unwrap();
    assert!(
        scan.contains("model\\-only"),
        "the scan page documents --model-only"
    );
    // A folder that cannot be created is an error naming it.
    w.write("file", "x");
    let o = w.run(&["man", "--out", "file/sub"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("file/sub"), "{}", stderr(&o));
}

/// On a terminal (a pseudo-terminal from `script`, util-linux), a warning written while the
/// scan's progress bar is drawn gets a line of its own: the bar's line is cleared first and
/// the bar is drawn again below it.
#[test]
fn warnings_do_not_garble_the_progress_bar() {
    let w = Workdir::new();
    // Rows out of time order: the reader sorts them and warns.
    w.write(
        "logs/unsorted.csv",
        "t,actor_id,role,x,y,vx,vy,length,width\n\
         0.1,0,ego,1,0,10,0,4.5,1.8\n0.0,0,ego,0,0,10,0,4.5,1.8\n0.2,0,ego,2,0,10,0,4.5,1.8\n",
    );
    for i in 0..4 {
        w.write(
            &format!("logs/ok_{i}.csv"),
            crate::common::two_car_csv(60, 0.1),
        );
    }
    let bin = env!("CARGO_BIN_EXE_mlcp-audit");
    let o = Command::new("script")
        .args([
            "-qec",
            &format!("'{bin}' scan logs --ttc 2.5 --out out"),
            "/dev/null",
        ])
        .env("TERM", "xterm")
        .current_dir(w.path("."))
        .output()
        .expect("run script (util-linux)");
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        text.contains("scanning ["),
        "no progress bar was drawn: {text:?}"
    );
    let mut warnings = 0;
    for line in text.split('\n') {
        let Some(at) = line.find("WARN") else {
            continue;
        };
        warnings += 1;
        // What precedes the warning on its line, after the last clear-line sequence.
        let before = &line[..at];
        let before = before.rsplit("\u{1b}[2K").next().unwrap_or(before);
        let before = console::strip_ansi_codes(before);
        assert!(
            before.trim_start_matches('\r').is_empty() || before.as_ref() == "[",
            "a warning shares a line with the bar: {line:?}"
        );
    }
    assert!(
        warnings >= 1,
        "the unsorted log's warning is missing: {text:?}"
    );
}
