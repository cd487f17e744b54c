//! Room goals: named base poses per home, saved beside the map as `rooms.toml`, and
//! [`home_map`]: the home's map and rooms from a data directory, built and saved on first use.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::costmap::Costmap;
use super::map::{MapError, OccupancyGrid};
use crate::config_file::{self, ConfigError};
use crate::robot::kinematics::BasePose;

/// The name of the paper's home (the folder under `<data dir>/maps/`).
pub const PAPER_HOME: &str = "paper-home";

/// A goal pose for the base: where its origin should stop and which way it should face
/// (world frame: x east, y north, heading from +x counter-clockwise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomGoal {
    pub name: String,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

impl RoomGoal {
    pub fn pose(&self) -> BasePose {
        BasePose::new(self.x_m, self.y_m, self.heading_rad)
    }
}

/// The room goals of one home.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomGoals {
    pub home: String,
    #[serde(rename = "room")]
    pub rooms: Vec<RoomGoal>,
}

fn goal(name: &str, x_m: f64, y_m: f64, heading_rad: f64) -> RoomGoal {
    RoomGoal {
        name: name.into(),
        x_m,
        y_m,
        heading_rad,
    }
}

impl RoomGoals {
    /// The paper home's goals, chosen from `docs/ROBOT.md`'s layout (each is free in the
    /// inflated map, ≥ 0.45 m from walls and furniture; tested):
    /// - `bedroom` (4.0, 3.6) facing west: the open floor between the dresser and the door;
    /// - `bedroom-user` (3.6, 1.5) facing west: in front of the user in the wheelchair (who
    ///   faces east), clear of the aquarium;
    /// - `hallway` (5.75, 3.0) facing north: the hallway's middle;
    /// - `kitchen` (7.8, 3.6) facing east: inside the kitchen doorway;
    /// - `kitchen-table` (8.2, 3.25) facing east: north of the table, the arm (to the robot's
    ///   right) towards the table top where the energy drink stands.
    pub fn paper_home() -> Self {
        use std::f64::consts::{FRAC_PI_2, PI};
        RoomGoals {
            home: PAPER_HOME.into(),
            rooms: vec![
                goal("bedroom", 4.0, 3.6, PI),
                goal("bedroom-user", 3.6, 1.5, PI),
                goal("hallway", 5.75, 3.0, FRAC_PI_2),
                goal("kitchen", 7.8, 3.6, 0.0),
                goal("kitchen-table", 8.2, 3.25, 0.0),
            ],
        }
    }

    pub fn get(&self, name: &str) -> Option<&RoomGoal> {
        self.rooms.iter().find(|r| r.name == name)
    }

    /// The names, comma-separated (for error messages).
    pub fn names(&self) -> String {
        self.rooms
            .iter()
            .map(|r| r.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Goals the base's origin cannot occupy in this costmap.
    pub fn blocked<'a>(&'a self, costmap: &Costmap) -> Vec<&'a RoomGoal> {
        self.rooms
            .iter()
            .filter(|r| !costmap.is_free(r.x_m, r.y_m))
            .collect()
    }

    /// Reads and checks `rooms.toml` (errors name file, line, field and value).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (rooms, _text): (RoomGoals, String) = config_file::read_toml(path)?;
        rooms.validate(path)?;
        Ok(rooms)
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        for (i, r) in self.rooms.iter().enumerate() {
            if r.name.trim().is_empty() {
                return Err(ConfigError::general(
                    path,
                    format!("room[{i}].name"),
                    "a room needs a name",
                ));
            }
            for (field, v) in [
                ("x_m", r.x_m),
                ("y_m", r.y_m),
                ("heading_rad", r.heading_rad),
            ] {
                if !v.is_finite() {
                    let mut e = ConfigError::general(
                        path,
                        format!("room[{i}].{field}"),
                        "must be a finite number",
                    );
                    e.value = Some(v.to_string());
                    return Err(e);
                }
            }
            if self.rooms[..i].iter().any(|o| o.name == r.name) {
                let mut e =
                    ConfigError::general(path, format!("room[{i}].name"), "duplicate room name");
                e.value = Some(format!("{:?}", r.name));
                return Err(e);
            }
        }
        Ok(())
    }

    /// Writes `rooms.toml`.
    pub fn save(&self, path: &Path) -> Result<(), HomeMapError> {
        let body = toml::to_string(self).map_err(|e| HomeMapError::Serialize(e.to_string()))?;
        let text = format!(
            "# Room goals for navigation: base origin (x_m, y_m) and heading_rad in the map frame\n\
             # (x east, y north, heading counter-clockwise from east).\n{body}"
        );
        std::fs::write(path, text).map_err(|source| HomeMapError::Write {
            file: path.to_path_buf(),
            source,
        })
    }
}

/// Problems getting a home's map and rooms.
#[derive(Debug, thiserror::Error)]
pub enum HomeMapError {
    #[error(transparent)]
    Map(#[from] MapError),
    #[error(transparent)]
    Rooms(#[from] ConfigError),
    #[error("{file}: cannot write: {source}")]
    Write {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write the room goals: {0}")]
    Serialize(String),
}

/// A home's map and room goals, and where they live.
#[derive(Clone, Debug)]
pub struct HomeMap {
    pub dir: PathBuf,
    pub grid: OccupancyGrid,
    pub rooms: RoomGoals,
    /// Built from the simulation in this call (no map was saved yet).
    pub built: bool,
}

/// `<data dir>/maps/paper-home/`.
pub fn home_map_dir(data_dir: &Path) -> PathBuf {
    data_dir.join("maps").join(PAPER_HOME)
}

/// The room goals in `dir/rooms.toml`; a file someone edited for this home is kept, a missing
/// one is written with the paper home's defaults.
pub fn rooms_in(dir: &Path) -> Result<RoomGoals, HomeMapError> {
    let rooms_path = dir.join("rooms.toml");
    if rooms_path.exists() {
        Ok(RoomGoals::load(&rooms_path)?)
    } else {
        let r = RoomGoals::paper_home();
        r.save(&rooms_path)?;
        Ok(r)
    }
}

/// The paper home's map and rooms from `<data dir>/maps/paper-home/`, built from the
/// simulation and saved there on first use (and the default rooms written if missing).
pub fn home_map(data_dir: &Path) -> Result<HomeMap, HomeMapError> {
    load_or_build(&home_map_dir(data_dir))
}

/// The map and rooms in `dir` (`map.yaml`, `map.pgm`, `rooms.toml`); a missing map is built
/// from the simulation and saved, missing rooms are the paper home's defaults, saved.
pub fn load_or_build(dir: &Path) -> Result<HomeMap, HomeMapError> {
    let yaml = dir.join("map.yaml");
    let (grid, built) = if yaml.exists() {
        (OccupancyGrid::load_ros(&yaml)?, false)
    } else {
        let g = OccupancyGrid::paper_home();
        g.save_ros(dir)?;
        (g, true)
    };
    let rooms = rooms_in(dir)?;
    Ok(HomeMap {
        dir: dir.to_path_buf(),
        grid,
        rooms,
        built,
    })
}

#[cfg(test)]
mod tests {
    use super::super::costmap::InflationParams;
    use super::*;

    #[test]
    fn the_paper_homes_goals_are_free_in_the_inflated_map() {
        let cm = Costmap::new(&OccupancyGrid::paper_home(), InflationParams::default());
        let rooms = RoomGoals::paper_home();
        assert!(rooms.blocked(&cm).is_empty(), "{:?}", rooms.blocked(&cm));
        for r in &rooms.rooms {
            assert!(
                cm.clearance_m(r.x_m, r.y_m) >= 0.449,
                "{} {}",
                r.name,
                cm.clearance_m(r.x_m, r.y_m)
            );
        }
        for name in [
            "bedroom",
            "bedroom-user",
            "hallway",
            "kitchen",
            "kitchen-table",
        ] {
            assert!(rooms.get(name).is_some(), "{name}");
        }
    }

    #[test]
    fn rooms_round_trip_and_first_use_builds_and_saves_the_map() {
        let data = tempfile::tempdir().unwrap();
        let first = home_map(data.path()).unwrap();
        assert!(first.built);
        let dir = home_map_dir(data.path());
        for f in ["map.yaml", "map.pgm", "rooms.toml"] {
            assert!(dir.join(f).exists(), "{f}");
        }
        let second = home_map(data.path()).unwrap();
        assert!(!second.built);
        assert_eq!(second.grid, first.grid);
        assert_eq!(second.rooms, RoomGoals::paper_home());
    }

    #[test]
    fn bad_rooms_files_name_the_line_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rooms.toml");
        std::fs::write(
            &p,
            "home = \"h\"\n[[room]]\nname = \"a\"\nx_m = \"far\"\ny_m = 1.0\nheading_rad = 0.0\n",
        )
        .unwrap();
        let e = RoomGoals::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("rooms.toml:4") && e.contains("room[0].x_m") && e.contains("far"),
            "{e}"
        );
        std::fs::write(&p, "home = \"h\"\n[[room]]\nname = \"a\"\nx_m = 1.0\ny_m = 1.0\nheading_rad = 0.0\n[[room]]\nname = \"a\"\nx_m = 2.0\ny_m = 1.0\nheading_rad = 0.0\n").unwrap();
        let e = RoomGoals::load(&p).unwrap_err().to_string();
        assert!(e.contains("room[1].name") && e.contains("duplicate"), "{e}");
        std::fs::write(
            &p,
            "home = \"h\"\n[[room]]\nname = \"a\"\nx_m = 1.0\ny_m = 1.0\n",
        )
        .unwrap();
        let e = RoomGoals::load(&p).unwrap_err().to_string();
        assert!(e.contains("heading_rad"), "{e}");
    }
}
