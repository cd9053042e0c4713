//! URDF: the visual meshes of an articulated object's links, placed at the zero joint pose.

use std::collections::HashMap;
use std::path::Path;

use crate::math::{Mat4, Quat, Vec3};

use super::super::error::SceneError;
use super::super::gltf_loader::{merge_meshes, read_gltf};
use super::super::mesh::Mesh;

/// The object's label source (the first visual mesh's node name, else the robot name) and all link visual meshes of a URDF file, in the URDF root frame, with every
/// joint at its zero position (articulated objects become static geometry).
pub(crate) fn load_urdf_visuals(path: &Path) -> Result<(String, Vec<Mesh>), SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError::io(path, e))?;
    let err = |message: String| SceneError::Urdf {
        path: path.to_path_buf(),
        message,
    };
    let doc = roxmltree::Document::parse(&text).map_err(|e| err(e.to_string()))?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(err(format!(
            "root element is <{}>, expected <robot>",
            robot.tag_name().name()
        )));
    }
    let mut name = robot
        .attribute("name")
        .unwrap_or("articulated_object")
        .to_string();
    let mut named_by_mesh = false;

    // parent link of each child link, with the joint origin
    let mut parent_of: HashMap<String, (String, Mat4)> = HashMap::new();
    for joint in robot.children().filter(|n| n.has_tag_name("joint")) {
        let jname = joint.attribute("name").unwrap_or("?");
        let child_of = |tag: &str| -> Result<String, SceneError> {
            joint
                .children()
                .find(|n| n.has_tag_name(tag))
                .and_then(|n| n.attribute("link"))
                .map(str::to_string)
                .ok_or_else(|| err(format!("joint `{jname}` has no <{tag} link=...>")))
        };
        let parent = child_of("parent")?;
        let child = child_of("child")?;
        let origin = origin_of(&joint, &format!("joint `{jname}`")).map_err(err)?;
        parent_of.insert(child, (parent, origin));
    }
    let link_pose = |link: &str| -> Result<Mat4, SceneError> {
        let mut pose = Mat4::IDENTITY;
        let mut current = link.to_string();
        for _ in 0..=parent_of.len() {
            match parent_of.get(&current) {
                Some((parent, origin)) => {
                    pose = *origin * pose;
                    current = parent.clone();
                }
                None => return Ok(pose),
            }
        }
        Err(err(format!("joint chain of link `{link}` has a cycle")))
    };

    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let mut meshes = Vec::new();
    for link in robot.children().filter(|n| n.has_tag_name("link")) {
        let lname = link.attribute("name").unwrap_or("?");
        let pose = link_pose(lname)?;
        for visual in link.children().filter(|n| n.has_tag_name("visual")) {
            let what = format!("link `{lname}` visual");
            let origin = origin_of(&visual, &what).map_err(err)?;
            let Some(mesh) = visual
                .children()
                .find(|n| n.has_tag_name("geometry"))
                .and_then(|g| g.children().find(|n| n.has_tag_name("mesh")))
            else {
                // Primitive visuals (box, cylinder) are not used by ReplicaCAD; skip them.
                continue;
            };
            let file = mesh
                .attribute("filename")
                .ok_or_else(|| err(format!("{what}: <mesh> has no filename")))?;
            let file = file.strip_prefix("package://").unwrap_or(file);
            let scale = match mesh.attribute("scale") {
                Some(s) => Vec3::from(
                    parse_floats::<3>(s).map_err(|m| err(format!("{what}: scale: {m}")))?,
                ),
                None => Vec3::ONE,
            };
            let asset = dir.join(file);
            if !asset.is_file() {
                return Err(SceneError::MissingReference {
                    path: path.to_path_buf(),
                    what: format!("{what} mesh"),
                    reference: file.to_string(),
                    hint: String::new(),
                });
            }
            // URDF meshes are used in their file coordinates (no glTF Y-up conversion),
            // as Habitat does.
            let transform = pose * origin * Mat4::from_scale(scale);
            let objects = read_gltf(&asset)?;
            if !named_by_mesh && let Some(first) = objects.first() {
                name = first.label.clone().unwrap_or_else(|| first.name.clone());
                named_by_mesh = true;
            }
            for mut m in merge_meshes(objects) {
                m.transform(&transform);
                meshes.push(m);
            }
        }
    }
    Ok((name, meshes))
}

/// The `<origin xyz rpy>` child of a URDF element (identity when absent).
fn origin_of(node: &roxmltree::Node, what: &str) -> Result<Mat4, String> {
    let Some(origin) = node.children().find(|n| n.has_tag_name("origin")) else {
        return Ok(Mat4::IDENTITY);
    };
    let xyz = match origin.attribute("xyz") {
        Some(s) => parse_floats::<3>(s).map_err(|m| format!("{what}: origin xyz: {m}"))?,
        None => [0.0; 3],
    };
    let rpy = match origin.attribute("rpy") {
        Some(s) => parse_floats::<3>(s).map_err(|m| format!("{what}: origin rpy: {m}"))?,
        None => [0.0; 3],
    };
    // URDF rpy: fixed-axis roll (X), pitch (Y), yaw (Z): R = Rz(yaw) * Ry(pitch) * Rx(roll).
    let rotation = Quat::from_rotation_z(rpy[2])
        * Quat::from_rotation_y(rpy[1])
        * Quat::from_rotation_x(rpy[0]);
    Ok(Mat4::from_rotation_translation(rotation, Vec3::from(xyz)))
}

/// Parses `N` numbers separated by spaces and/or commas (`"1 2 3"`, `"1.0, 1.0, 1.0"`).
fn parse_floats<const N: usize>(s: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = s
        .split([' ', ',', '\t', '\n'])
        .filter(|p| !p.is_empty())
        .collect();
    if parts.len() != N {
        return Err(format!("expected {N} numbers, found `{s}`"));
    }
    let mut out = [0.0f32; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f32 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
        out[i] = v;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_space_and_comma_separated_numbers() {
        assert_eq!(parse_floats::<3>("1 2 3").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(
            parse_floats::<3>("0.01, -0.33, 0").unwrap(),
            [0.01, -0.33, 0.0]
        );
        assert!(parse_floats::<3>("1 2").is_err());
        assert!(parse_floats::<3>("1 nan 2").is_err());
    }
}
