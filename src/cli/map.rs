//! `myoteleop map`: builds the home's occupancy map from the simulation (door open), saves it
//! in ROS `map_server` format with the room goals beside it, and prints grid and rooms.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::args::OutputFormat;
use crate::autonomy::navigate::{Costmap, InflationParams, Occupancy, OccupancyGrid, home_map_dir};
use crate::paths::DataPaths;

/// Options of `map`.
#[derive(Debug, Clone, Args)]
pub struct MapArgs {
    /// Folder for map.pgm, map.yaml and rooms.toml [default: <data dir>/maps/paper-home/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
}

#[derive(Serialize)]
struct RoomReport {
    name: String,
    x_m: f64,
    y_m: f64,
    heading_rad: f64,
    clearance_m: f64,
    free: bool,
}

#[derive(Serialize)]
struct MapReport {
    dir: PathBuf,
    width_cells: usize,
    height_cells: usize,
    resolution_m: f64,
    origin_m: [f64; 2],
    occupied_cells: usize,
    inflation_radius_m: f64,
    rooms: Vec<RoomReport>,
}

/// Runs `map`.
pub fn run(a: &MapArgs, paths: &DataPaths) -> anyhow::Result<()> {
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| home_map_dir(&paths.data_dir));
    let grid = OccupancyGrid::paper_home();
    grid.save_ros(&dir)?;
    let rooms = crate::autonomy::navigate::rooms::rooms_in(&dir)?;
    let cm = Costmap::new(&grid, InflationParams::default());
    let report = MapReport {
        dir: dir.clone(),
        width_cells: grid.width,
        height_cells: grid.height,
        resolution_m: grid.resolution_m,
        origin_m: grid.origin_m,
        occupied_cells: grid
            .cells
            .iter()
            .filter(|c| **c == Occupancy::Occupied)
            .count(),
        inflation_radius_m: cm.params.inflation_radius_m,
        rooms: rooms
            .rooms
            .iter()
            .map(|r| RoomReport {
                name: r.name.clone(),
                x_m: r.x_m,
                y_m: r.y_m,
                heading_rad: r.heading_rad,
                clearance_m: cm.clearance_m(r.x_m, r.y_m),
                free: cm.is_free(r.x_m, r.y_m),
            })
            .collect(),
    };
    match a.format {
        OutputFormat::Json => println!("{}", serde_json::to_string(&report)?),
        OutputFormat::Table => {
            println!("map saved to {}", dir.display());
            println!(
                "grid {} × {} cells at {} m (origin {:.2}, {:.2}); {} occupied; inflation {:.2} m",
                report.width_cells,
                report.height_cells,
                report.resolution_m,
                report.origin_m[0],
                report.origin_m[1],
                report.occupied_cells,
                report.inflation_radius_m
            );
            println!(
                "{:<16} {:>7} {:>7} {:>9} {:>10}  free",
                "room", "x m", "y m", "heading", "clearance"
            );
            for r in &report.rooms {
                println!(
                    "{:<16} {:>7.2} {:>7.2} {:>9.2} {:>10.2}  {}",
                    r.name,
                    r.x_m,
                    r.y_m,
                    r.heading_rad,
                    r.clearance_m,
                    if r.free {
                        "yes"
                    } else {
                        "NO (inside the inflation zone)"
                    }
                );
            }
        }
    }
    Ok(())
}
