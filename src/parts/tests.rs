use glam::Vec2;

use super::*;

const RED: [u8; 4] = [210, 30, 30, 255];
const BLUE: [u8; 4] = [30, 40, 200, 255];

/// A red horizontal bar and a blue vertical bar crossing it, drawn in the given order.
fn crossed_bars(red_x: u32, blue_x: u32, red_on_top: bool) -> Pixmap {
    let mut p = Pixmap::new(64, 50);
    let red = [red_x, 20, red_x + 40, 30];
    let blue = [blue_x, 5, blue_x + 8, 45];
    if red_on_top {
        p.fill_rect(blue, BLUE);
        p.fill_rect(red, RED);
    } else {
        p.fill_rect(red, RED);
        p.fill_rect(blue, BLUE);
    }
    p
}

/// The part label colour at every pixel of `rgba` in `picture`.
fn parts_under(picture: &Pixmap, labels: &Pixmap, rgba: [u8; 4]) -> Vec<[u8; 4]> {
    let mut out: Vec<[u8; 4]> = Vec::new();
    for (px, lab) in picture
        .data()
        .chunks_exact(4)
        .zip(labels.data().chunks_exact(4))
    {
        let lab = [lab[0], lab[1], lab[2], lab[3]];
        if px == rgba && !out.contains(&lab) {
            out.push(lab);
        }
    }
    out
}

#[test]
fn parts_that_swap_depth_are_matched_by_colour_and_the_hidden_pieces_rejoin() {
    // Pose A: blue in front cuts the red bar in two; pose B: red in front cuts the blue.
    let a = crossed_bars(5, 20, false);
    let b = crossed_bars(11, 16, true);
    let found = find_parts([&a, &b], Vec2::ZERO, &PartSettings::default()).expect("two parts");
    assert_eq!(found.count, 2);
    for (pose, picture) in [&a, &b].into_iter().enumerate() {
        let red = parts_under(picture, &found.labels[pose], RED);
        let blue = parts_under(picture, &found.labels[pose], BLUE);
        assert_eq!(red.len(), 1, "pose {pose}: both red pieces are one part");
        assert_eq!(blue.len(), 1, "pose {pose}: both blue pieces are one part");
        assert_ne!(red, blue);
        assert_eq!(red[0][3], 255);
    }
    let red_a = parts_under(&a, &found.labels[0], RED);
    let red_b = parts_under(&b, &found.labels[1], RED);
    assert_eq!(red_a, red_b, "the red part of A is the red part of B");
}

#[test]
fn the_part_that_covers_the_other_in_both_poses_is_drawn_last() {
    let a = crossed_bars(5, 20, false);
    let b = crossed_bars(11, 16, false);
    let found = find_parts([&a, &b], Vec2::ZERO, &PartSettings::default()).unwrap();
    let blue = parts_under(&a, &found.labels[0], BLUE)[0];
    let front = *found.order.last().unwrap();
    let [r, g, bl] = FoundParts::label_colour(front);
    assert_eq!(blue, [r, g, bl, 255], "blue covers red in both poses");
    // And with red on top in both, red is in front.
    let a = crossed_bars(5, 20, true);
    let b = crossed_bars(11, 16, true);
    let found = find_parts([&a, &b], Vec2::ZERO, &PartSettings::default()).unwrap();
    let red = parts_under(&a, &found.labels[0], RED)[0];
    let [r, g, bl] = FoundParts::label_colour(*found.order.last().unwrap());
    assert_eq!(red, [r, g, bl, 255]);
}

#[test]
fn one_part_or_unrelated_poses_give_no_parts() {
    let mut one = Pixmap::new(30, 30);
    one.fill_rect([5, 5, 25, 25], RED);
    let mut moved = Pixmap::new(30, 30);
    moved.fill_rect([8, 5, 28, 25], RED);
    assert_eq!(
        find_parts([&one, &moved], Vec2::ZERO, &PartSettings::default()),
        None,
        "a figure of one colour is one part"
    );
    // Different characters: nothing alike in colour, place or size.
    let mut other = Pixmap::new(30, 30);
    other.fill_rect([0, 0, 4, 4], [20, 220, 20, 255]);
    other.fill_rect([26, 26, 30, 30], [250, 250, 250, 255]);
    let bars = crossed_bars(5, 20, false);
    assert_eq!(
        find_parts([&bars, &other], Vec2::ZERO, &PartSettings::default()),
        None
    );
}

#[test]
fn a_part_in_one_pose_only_joins_its_neighbour() {
    // A red body with a blue arm beside it; in pose B the arm is lower and grows a green
    // patch at its end: no partner in A.
    let figure = |arm_y: u32| {
        let mut p = Pixmap::new(64, 70);
        p.fill_rect([10, 5, 40, 45], RED);
        p.fill_rect([40, arm_y, 48, arm_y + 25], BLUE);
        p
    };
    let a = figure(8);
    let mut b = figure(26);
    b.fill_rect([40, 51, 48, 61], [20, 200, 40, 255]);
    let found = find_parts([&a, &b], Vec2::ZERO, &PartSettings::default()).unwrap();
    assert_eq!(found.count, 2);
    let green = parts_under(&b, &found.labels[1], [20, 200, 40, 255]);
    let blue = parts_under(&b, &found.labels[1], BLUE);
    assert_eq!(green, blue, "the patch moves with the bar it grows from");
}
