//! [`OccupancyGrid`]: the home's 2-D occupancy map, built from the simulation's scene and kept
//! in ROS `map_server` format (`map.pgm` + `map.yaml`) so Nav2's tools can read it.
//!
//! Built from the rapier scene by one box query per cell (the cell's footprint from 1 cm to
//! 2.1 m above the floor, shrunk by 0.1 mm so touching a wall's face does not count): a cell is
//! occupied when it overlaps anything the base must keep away from (walls, furniture, the
//! wheelchair, the user's body, the door leaf at the map's opening angle, fixtures such as the
//! aquarium and curtain). Movable objects and the robot itself are left out.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::robot::home::Kind;
use crate::robot::sim::{SimConfig, SimRobot};

/// ROS's trinary PGM values: occupied black, free white, unknown grey.
const PGM_OCCUPIED: u8 = 0;
const PGM_FREE: u8 = 254;
const PGM_UNKNOWN: u8 = 205;
/// `map_server`'s usual thresholds (occupancy probability p = (255 − value) / 255).
pub const OCCUPIED_THRESH: f64 = 0.65;
pub const FREE_THRESH: f64 = 0.25;
/// Map resolution (m per cell).
pub const RESOLUTION_M: f64 = 0.05;

/// One cell's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Occupancy {
    Free,
    Occupied,
    /// Neither (a loaded map's grey cells); the planner treats it as an obstacle.
    Unknown,
}

/// Errors reading or writing a map; each names the file and, for a bad field, its value.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("{file}: cannot {action}: {source}")]
    Io {
        file: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    #[error("{file}:{line}: field `{field}` = {value:?}: {message}")]
    Field {
        file: PathBuf,
        line: usize,
        field: String,
        value: String,
        message: String,
    },
    #[error("{file}: field `{field}` is missing")]
    Missing { file: PathBuf, field: &'static str },
    #[error("{file}: not a binary PGM (P5) image: {message}")]
    Pgm { file: PathBuf, message: String },
}

/// A row-major occupancy grid; cell (0, 0) is the south-west corner at `origin_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
    /// World (x, y) of the south-west corner of cell (0, 0), m (ROS's `origin`).
    pub origin_m: [f64; 2],
    /// Row-major from the south: index = row · width + column.
    pub cells: Vec<Occupancy>,
}

impl OccupancyGrid {
    /// An all-free grid.
    pub fn new(width: usize, height: usize, resolution_m: f64, origin_m: [f64; 2]) -> Self {
        Self {
            width,
            height,
            resolution_m,
            origin_m,
            cells: vec![Occupancy::Free; width * height],
        }
    }

    /// The paper home's map: the default simulation (door open 90°, as a mapping run would
    /// leave it) at 5 cm cells, spanning the outer walls.
    pub fn paper_home() -> Self {
        let sim = SimRobot::with_config(&SimConfig::default())
            .expect("the default simulation configuration is valid");
        Self::from_sim(&sim, RESOLUTION_M)
    }

    /// Builds the map of a simulation's static scene (see the module docs).
    pub fn from_sim(sim: &SimRobot, resolution_m: f64) -> Self {
        let (x0, y0, x1, y1) = (-0.05, -0.05, 10.05, 5.05);
        let width = ((x1 - x0) / resolution_m).round() as usize;
        let height = ((y1 - y0) / resolution_m).round() as usize;
        let mut grid = Self::new(width, height, resolution_m, [x0, y0]);
        let blocks = |k: Kind| {
            matches!(
                k,
                Kind::Wall
                    | Kind::Furniture
                    | Kind::Wheelchair
                    | Kind::User
                    | Kind::Door
                    | Kind::Fixture
            )
        };
        let half = resolution_m / 2.0 - 1e-4;
        let scene = sim.scene();
        for row in 0..height {
            for col in 0..width {
                let [cx, cy] = grid.cell_centre(col, row);
                let pose = Isometry3::translation(cx, cy, 1.06);
                let hit = !scene
                    .intersecting(&pose, [half, half, 1.05], |info| blocks(info.kind))
                    .is_empty();
                if hit {
                    grid.cells[row * width + col] = Occupancy::Occupied;
                }
            }
        }
        grid
    }

    /// World centre (m) of a cell.
    pub fn cell_centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.origin_m[0] + (col as f64 + 0.5) * self.resolution_m,
            self.origin_m[1] + (row as f64 + 0.5) * self.resolution_m,
        ]
    }

    /// The cell (column, row) holding a world point, if inside the grid.
    pub fn cell_of(&self, x_m: f64, y_m: f64) -> Option<(usize, usize)> {
        cell_in(
            self.origin_m,
            self.resolution_m,
            (self.width, self.height),
            x_m,
            y_m,
        )
    }

    pub fn get(&self, col: usize, row: usize) -> Occupancy {
        self.cells[row * self.width + col]
    }

    /// The state at a world point (outside the grid: unknown).
    pub fn at(&self, x_m: f64, y_m: f64) -> Occupancy {
        self.cell_of(x_m, y_m)
            .map_or(Occupancy::Unknown, |(c, r)| self.get(c, r))
    }

    /// Writes `map.pgm` and `map.yaml` (trinary mode) into `dir`, creating it.
    pub fn save_ros(&self, dir: &Path) -> Result<(), MapError> {
        std::fs::create_dir_all(dir).map_err(|source| MapError::Io {
            file: dir.to_path_buf(),
            action: "create the folder",
            source,
        })?;
        let pgm = dir.join("map.pgm");
        let mut bytes = format!(
            "P5\n# myoteleop occupancy map\n{} {}\n255\n",
            self.width, self.height
        )
        .into_bytes();
        // Image rows run from the top (north) down.
        for row in (0..self.height).rev() {
            for col in 0..self.width {
                bytes.push(match self.get(col, row) {
                    Occupancy::Free => PGM_FREE,
                    Occupancy::Occupied => PGM_OCCUPIED,
                    Occupancy::Unknown => PGM_UNKNOWN,
                });
            }
        }
        write_file(&pgm, &bytes)?;
        let mut yaml = String::new();
        let _ = writeln!(yaml, "image: map.pgm");
        let _ = writeln!(yaml, "mode: trinary");
        let _ = writeln!(yaml, "resolution: {}", self.resolution_m);
        let _ = writeln!(
            yaml,
            "origin: [{}, {}, 0.0]",
            self.origin_m[0], self.origin_m[1]
        );
        let _ = writeln!(yaml, "negate: 0");
        let _ = writeln!(yaml, "occupied_thresh: {OCCUPIED_THRESH}");
        let _ = writeln!(yaml, "free_thresh: {FREE_THRESH}");
        write_file(&dir.join("map.yaml"), yaml.as_bytes())
    }

    /// Reads a `map_server` map: the YAML (flat `key: value` lines, `origin` as a `[x, y, yaw]`
    /// list; a yaw other than 0 is refused) and the PGM it names, relative to the YAML's folder.
    pub fn load_ros(yaml_path: &Path) -> Result<Self, MapError> {
        let text = std::fs::read_to_string(yaml_path).map_err(|source| MapError::Io {
            file: yaml_path.to_path_buf(),
            action: "read",
            source,
        })?;
        let meta = MapYaml::parse(yaml_path, &text)?;
        let image = yaml_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&meta.image);
        let bytes = std::fs::read(&image).map_err(|source| MapError::Io {
            file: image.clone(),
            action: "read",
            source,
        })?;
        let (width, height, maxval, pixels) = parse_pgm(&image, &bytes)?;
        let mut grid = Self::new(width, height, meta.resolution_m, meta.origin_m);
        for row in 0..height {
            let img_row = height - 1 - row;
            for col in 0..width {
                let v = f64::from(pixels[img_row * width + col]) / f64::from(maxval);
                let p = if meta.negate { v } else { 1.0 - v };
                grid.cells[row * width + col] = if p > meta.occupied_thresh {
                    Occupancy::Occupied
                } else if p < meta.free_thresh {
                    Occupancy::Free
                } else {
                    Occupancy::Unknown
                };
            }
        }
        Ok(grid)
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), MapError> {
    std::fs::write(path, bytes).map_err(|source| MapError::Io {
        file: path.to_path_buf(),
        action: "write",
        source,
    })
}

/// The fields of a `map_server` YAML we use.
#[derive(Debug)]
struct MapYaml {
    image: String,
    resolution_m: f64,
    origin_m: [f64; 2],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
}

impl MapYaml {
    fn parse(file: &Path, text: &str) -> Result<Self, MapError> {
        let bad = |line: usize, field: &str, value: &str, message: &str| MapError::Field {
            file: file.to_path_buf(),
            line,
            field: field.to_string(),
            value: value.to_string(),
            message: message.to_string(),
        };
        let number = |line: usize, field: &str, value: &str| -> Result<f64, MapError> {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(line, field, value, "expected a finite number"))
        };
        let (mut image, mut resolution, mut origin, mut negate, mut occ, mut free) =
            (None, None, None, None, None, None);
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let Some((key, value)) = content.split_once(':') else {
                return Err(bad(line, content, "", "expected `key: value`"));
            };
            let (key, value) = (key.trim(), value.trim().trim_matches(['"', '\'']));
            match key {
                "image" => {
                    if value.is_empty() {
                        return Err(bad(line, key, value, "expected an image file name"));
                    }
                    image = Some(value.to_string());
                }
                "resolution" => {
                    let r = number(line, key, value)?;
                    if r <= 0.0 {
                        return Err(bad(line, key, value, "must be greater than 0 (m per cell)"));
                    }
                    resolution = Some(r);
                }
                "origin" => {
                    let inner = value
                        .strip_prefix('[')
                        .and_then(|v| v.strip_suffix(']'))
                        .ok_or_else(|| bad(line, key, value, "expected a list [x, y, yaw]"))?;
                    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
                    if parts.len() != 3 {
                        return Err(bad(line, key, value, "expected three numbers [x, y, yaw]"));
                    }
                    let x = number(line, "origin[0]", parts[0])?;
                    let y = number(line, "origin[1]", parts[1])?;
                    let yaw = number(line, "origin[2]", parts[2])?;
                    if yaw.abs() > 1e-9 {
                        return Err(bad(
                            line,
                            "origin[2]",
                            parts[2],
                            "rotated maps are not supported (yaw must be 0)",
                        ));
                    }
                    origin = Some([x, y]);
                }
                "negate" => {
                    negate = Some(match value {
                        "0" | "false" => false,
                        "1" | "true" => true,
                        _ => return Err(bad(line, key, value, "expected 0 or 1")),
                    })
                }
                "occupied_thresh" | "free_thresh" => {
                    let t = number(line, key, value)?;
                    if !(0.0..=1.0).contains(&t) {
                        return Err(bad(line, key, value, "must be between 0 and 1"));
                    }
                    if key == "free_thresh" {
                        free = Some((line, t));
                    } else {
                        occ = Some((line, t));
                    }
                }
                "mode" if !matches!(value, "trinary" | "scale") => {
                    return Err(bad(line, key, value, "supported modes: trinary, scale"));
                }
                _ => {} // map_server ignores keys it does not know; so do we
            }
        }
        let missing = |field| MapError::Missing {
            file: file.to_path_buf(),
            field,
        };
        let (occ_line, occupied_thresh) = occ.ok_or_else(|| missing("occupied_thresh"))?;
        let (_, free_thresh) = free.ok_or_else(|| missing("free_thresh"))?;
        if free_thresh >= occupied_thresh {
            return Err(bad(
                occ_line,
                "occupied_thresh",
                &occupied_thresh.to_string(),
                "must be greater than free_thresh",
            ));
        }
        Ok(MapYaml {
            image: image.ok_or_else(|| missing("image"))?,
            resolution_m: resolution.ok_or_else(|| missing("resolution"))?,
            origin_m: origin.ok_or_else(|| missing("origin"))?,
            negate: negate.ok_or_else(|| missing("negate"))?,
            occupied_thresh,
            free_thresh,
        })
    }
}

/// Parses a binary PGM: width, height, maxval (≤ 255) and the pixels (top row first).
fn parse_pgm(file: &Path, bytes: &[u8]) -> Result<(usize, usize, u16, Vec<u8>), MapError> {
    let bad = |message: String| MapError::Pgm {
        file: file.to_path_buf(),
        message,
    };
    let mut pos = 0;
    let token = |pos: &mut usize| -> Option<String> {
        loop {
            while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                *pos += 1;
            }
            if *pos < bytes.len() && bytes[*pos] == b'#' {
                while *pos < bytes.len() && bytes[*pos] != b'\n' {
                    *pos += 1;
                }
                continue;
            }
            break;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (start < *pos).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos).ok_or_else(|| bad("the file is empty".into()))?;
    if magic != "P5" {
        return Err(bad(format!("magic number {magic:?}, expected \"P5\"")));
    }
    let dim = |name: &str, pos: &mut usize| -> Result<usize, MapError> {
        let t = token(pos).ok_or_else(|| bad(format!("the header ends before the {name}")))?;
        t.parse::<usize>()
            .ok()
            .filter(|v| *v > 0 && *v <= 100_000)
            .ok_or_else(|| bad(format!("{name} {t:?} is not a size between 1 and 100000")))
    };
    let width = dim("width", &mut pos)?;
    let height = dim("height", &mut pos)?;
    let maxval = dim("maxval", &mut pos)?;
    if maxval > 255 {
        return Err(bad(format!(
            "maxval {maxval}: only 8-bit images are supported"
        )));
    }
    pos += 1; // the single whitespace after maxval
    let need = width * height;
    let data = bytes.get(pos..).unwrap_or(&[]);
    if data.len() < need {
        return Err(bad(format!(
            "{width}×{height} needs {need} pixels, the file holds {}",
            data.len()
        )));
    }
    Ok((width, height, maxval as u16, data[..need].to_vec()))
}

/// The cell (column, row) of a `size` = (width, height) grid at `origin_m` holding a world
/// point, if inside (the map and the costmap share the geometry).
pub(super) fn cell_in(
    origin_m: [f64; 2],
    resolution_m: f64,
    size: (usize, usize),
    x_m: f64,
    y_m: f64,
) -> Option<(usize, usize)> {
    let c = ((x_m - origin_m[0]) / resolution_m).floor();
    let r = ((y_m - origin_m[1]) / resolution_m).floor();
    if c.is_finite() && r.is_finite() && c >= 0.0 && r >= 0.0 {
        let (c, r) = (c as usize, r as usize);
        (c < size.0 && r < size.1).then_some((c, r))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn home() -> OccupancyGrid {
        OccupancyGrid::paper_home()
    }

    #[test]
    fn furniture_and_walls_are_occupied_the_hallway_and_doorways_free() {
        let g = home();
        assert_eq!((g.width, g.height), (202, 102));
        for (name, x, y) in [
            ("bed", 0.8, 4.0),
            ("side table", 3.0, 2.5),
            ("kitchen table", 8.5, 2.4),
            ("wheelchair", 2.5, 1.5),
            ("fridge", 7.0, 4.6),
            ("counter", 9.6, 2.5),
            ("bedroom/hall wall", 5.0, 1.0),
            ("aquarium stand", 4.1, 0.25),
            ("open door leaf in the hallway", 5.4, 2.02),
        ] {
            assert_eq!(g.at(x, y), Occupancy::Occupied, "{name} at ({x}, {y})");
        }
        for (name, x, y) in [
            ("hallway", 5.75, 3.5),
            ("bedroom door opening", 5.0, 2.5),
            ("kitchen doorway", 6.5, 3.5),
            ("bedroom floor", 4.0, 3.5),
            ("kitchen floor", 7.8, 3.5),
        ] {
            assert_eq!(g.at(x, y), Occupancy::Free, "{name} at ({x}, {y})");
        }
        // A wall's neighbour cell is not occupied just by touching the wall's face.
        assert_eq!(g.at(4.925, 1.0), Occupancy::Free);
    }

    #[test]
    fn ros_files_round_trip() {
        let g = home();
        let dir = tempfile::tempdir().unwrap();
        g.save_ros(dir.path()).unwrap();
        let yaml = std::fs::read_to_string(dir.path().join("map.yaml")).unwrap();
        assert!(yaml.contains("resolution: 0.05") && yaml.contains("origin: [-0.05, -0.05, 0.0]"));
        let back = OccupancyGrid::load_ros(&dir.path().join("map.yaml")).unwrap();
        assert_eq!(back, g);
    }

    fn yaml_error(yaml: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        let g = OccupancyGrid::new(4, 3, 0.05, [0.0, 0.0]);
        g.save_ros(dir.path()).unwrap();
        let p = dir.path().join("map.yaml");
        std::fs::write(&p, yaml).unwrap();
        OccupancyGrid::load_ros(&p).unwrap_err().to_string()
    }

    const GOOD: &str = "image: map.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n";

    #[test]
    fn malformed_yaml_names_the_file_field_and_value() {
        let e = yaml_error(&GOOD.replace("resolution: 0.05", "resolution: fine"));
        assert!(
            e.contains("map.yaml:2") && e.contains("`resolution`") && e.contains("\"fine\""),
            "{e}"
        );
        let e = yaml_error(&GOOD.replace("resolution: 0.05", "resolution: -1"));
        assert!(e.contains("greater than 0"), "{e}");
        let e = yaml_error(&GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]"));
        assert!(e.contains("`origin`") && e.contains("[0.0, 0.0]"), "{e}");
        let e = yaml_error(&GOOD.replace("negate: 0", "negate: maybe"));
        assert!(e.contains("`negate`") && e.contains("maybe"), "{e}");
        let e = yaml_error(&GOOD.replace("free_thresh: 0.25", "free_thresh: 0.9"));
        assert!(
            e.contains("occupied_thresh") && e.contains("greater than free_thresh"),
            "{e}"
        );
        let e = yaml_error(&format!("{GOOD}mode: raw\n"));
        assert!(
            e.contains("map.yaml:7") && e.contains("`mode`") && e.contains("raw"),
            "{e}"
        );
        let e = yaml_error(&GOOD.replace("image: map.pgm\n", ""));
        assert!(e.contains("`image` is missing"), "{e}");
        let e = yaml_error(&GOOD.replace("map.pgm", "nothing.pgm"));
        assert!(
            e.contains("nothing.pgm") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn malformed_pgm_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("map.yaml"), GOOD).unwrap();
        for (bytes, needle) in [
            (&b"P2\n4 3\n255\n"[..], "magic"),
            (&b"P5\n4 3\n255\n\x00\x00"[..], "needs 12 pixels"),
            (&b"P5\n4 x\n255\n"[..], "height"),
            (&b""[..], "empty"),
        ] {
            std::fs::write(dir.path().join("map.pgm"), bytes).unwrap();
            let e = OccupancyGrid::load_ros(&dir.path().join("map.yaml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("map.pgm") && e.contains(needle), "{e}");
        }
    }
}
