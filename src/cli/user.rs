//! `myoteleop user create|list|set-mapping`: users are created from a profile template, and
//! take a template's mode mapping when their vocabulary changed.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use crate::paths::DataPaths;
use crate::profile::ProfileTemplate;
use crate::profile::template::BUILTIN;
use crate::store::{Store, User};

/// Users of the clinic.
#[derive(Debug, Clone, Subcommand)]
pub enum UserCommand {
    /// Create a user from a profile template.
    Create(CreateArgs),
    /// List the users in the database.
    List,
    /// Give a user the mode mapping of a template made for their vocabulary (after a
    /// vocabulary change left the old mapping binding gestures the user no longer has).
    SetMapping(SetMappingArgs),
}

/// Options of `user set-mapping`.
#[derive(Debug, Clone, Args)]
pub struct SetMappingArgs {
    /// The user's id.
    #[arg(long)]
    pub id: String,
    /// Profile template whose mapping to take: a TOML file or a built-in name.
    #[arg(long, value_name = "FILE|NAME")]
    pub template: String,
}

/// Options of `user create`.
#[derive(Debug, Clone, Args)]
pub struct CreateArgs {
    /// Pseudonymous id (letters, digits, - and _; at most 32).
    #[arg(long)]
    pub id: String,
    /// Profile template: a TOML file (e.g. profiles/study-participant.toml) or a built-in name
    /// (demo, study-participant, exploratory).
    #[arg(long, value_name = "FILE|NAME")]
    pub template: String,
    /// Name shown on screen (default: the id).
    #[arg(long)]
    pub name: Option<String>,
}

/// Loads a template from a path, or from the built-ins by name.
pub fn load_template(spec: &str) -> anyhow::Result<ProfileTemplate> {
    let path = Path::new(spec);
    if path.exists() {
        return Ok(ProfileTemplate::load(path)?);
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if let Some(t) = ProfileTemplate::builtin(&name) {
        if spec.contains('/') || spec.ends_with(".toml") {
            tracing::info!(
                spec,
                "template file not found; using the built-in template of that name"
            );
        }
        return Ok(t);
    }
    bail!(
        "no template file {spec}, and no built-in template of that name (built in: {})",
        BUILTIN.map(|(n, _)| n).join(", ")
    )
}

pub fn run(cmd: &UserCommand, paths: &DataPaths) -> anyhow::Result<()> {
    let store = Store::open(&paths.db)?;
    match cmd {
        UserCommand::Create(a) => {
            let t = load_template(&a.template)?;
            let created = chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true);
            let u = User::from_template(&a.id, a.name.as_deref().unwrap_or(&a.id), &t, created)?;
            store.create_user(&u)?;
            println!(
                "created user {} from template {} ({}); next: MVC calibration, e.g. myoteleop collect --user {} --protocol sessions/mvc.toml --headless",
                u.id,
                t.name,
                vocab_text(&u),
                u.id
            );
        }
        UserCommand::SetMapping(a) => {
            let t = load_template(&a.template)?;
            let u = store
                .set_mapping(&a.id, &t.mapping)
                .with_context(|| format!("user {}: mapping of template {}", a.id, t.name))?;
            println!(
                "user {} now uses the mode mapping of template {} ({} bindings; {})",
                u.id,
                t.name,
                u.mapping.bindings.len(),
                vocab_text(&u)
            );
        }
        UserCommand::List => {
            let users = store.users()?;
            if users.is_empty() {
                println!(
                    "no users yet; create one with: myoteleop user create --id ID --template profiles/study-participant.toml"
                );
                return Ok(());
            }
            println!(
                "{:<16} {:<20} {:<18} {:<24} MVC references",
                "id", "name", "template", "vocabulary"
            );
            for u in users {
                let refs: usize = u.mvc_reference_uv.values().map(|m| m.len()).sum();
                println!(
                    "{:<16} {:<20} {:<18} {:<24} {refs}",
                    u.id,
                    u.display_name,
                    u.template,
                    vocab_text(&u)
                );
            }
        }
    }
    Ok(())
}

fn vocab_text(u: &User) -> String {
    u.vocabulary
        .iter()
        .map(|(arm, v)| format!("{} {}", arm.name(), v.len()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Options of `export`.
#[derive(Debug, Clone, Args)]
pub struct ExportArgs {
    /// The user to export.
    #[arg(long)]
    pub user: String,
    /// Folder to write sessions.csv, trials.csv, windows.csv, questionnaires.csv, profile.json
    /// (the user, their days, recalibrations and model activation log) and the records as JSON
    /// Lines (task trials, Motion Tests, vocabulary decisions, models, donning checks) into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn export(a: &ExportArgs, paths: &DataPaths) -> anyhow::Result<()> {
    super::args::check_out_dir("--out", &a.out)?;
    let store = Store::open(&paths.db)?;
    let s = crate::store::export_user(&store, &a.user, &a.out)
        .with_context(|| format!("exporting user {}", a.user))?;
    println!(
        "exported user {}: {} sessions, {} trials, {} windows, {} questionnaires, {} task \
         trials, {} Motion Tests to {}",
        a.user,
        s.sessions,
        s.trials,
        s.windows,
        s.questionnaires,
        s.task_trials,
        s.motion_tests,
        s.dir.display()
    );
    Ok(())
}
