//! What a task is: which car the agent drives, which lane each car is on, and the cue patch.

use crate::config::{rgb, Cue, EnvConfig};

/// The layout of one task. There are as many tasks as cars.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskLayout {
    /// Lane of each car (car index = colour index).
    pub lanes: Vec<usize>,
    /// The car under the agent's control.
    pub controlled: usize,
    /// Colour of the top-left patch, if the cue shows one.
    pub patch: Option<[f32; 3]>,
}

pub fn n_tasks(cfg: &EnvConfig) -> usize {
    cfg.n_cars
}

/// The layout of `task` (0-based, below `n_tasks`).
pub fn layout(cfg: &EnvConfig, task: usize) -> TaskLayout {
    let n = cfg.n_cars;
    assert!(task < n, "task {task} out of range for {n} cars");
    match cfg.cue {
        // Same layout every task; the patch names the controlled car.
        Cue::Static => {
            TaskLayout { lanes: (0..n).collect(), controlled: task, patch: Some(rgb(cfg.car_colours[task])) }
        }
        // Car 0 is always driven and sits on lane `task`; the others fill the remaining lanes
        // in order, so every task shows a different picture of the same cars.
        Cue::Dynamic => {
            let mut others = (0..n).filter(|&l| l != task);
            let lanes = (0..n).map(|car| if car == 0 { task } else { others.next().unwrap() }).collect();
            TaskLayout { lanes, controlled: 0, patch: None }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dynamic_cue_moves_the_driven_car_and_keeps_lanes_distinct() {
        let cfg = EnvConfig { n_cars: 3, cue: Cue::Dynamic, ..Default::default() };
        for task in 0..3 {
            let l = layout(&cfg, task);
            assert_eq!(l.controlled, 0);
            assert_eq!(l.lanes[0], task);
            let mut lanes = l.lanes.clone();
            lanes.sort();
            assert_eq!(lanes, vec![0, 1, 2]);
        }
    }

    #[test]
    fn static_cue_keeps_lanes_and_shows_the_driven_colour() {
        let cfg = EnvConfig { n_cars: 4, ..Default::default() };
        for task in 0..4 {
            let l = layout(&cfg, task);
            assert_eq!(l.lanes, vec![0, 1, 2, 3]);
            assert_eq!(l.controlled, task);
            assert_eq!(l.patch, Some(rgb(cfg.car_colours[task])));
        }
    }
}
