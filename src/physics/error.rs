//! Errors of the physics module.

/// An error while building or querying the physics world.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// An object's mesh could not become a collider.
    #[error("object `{object}` (id {instance_id}): cannot build a trimesh collider: {message}")]
    Collider {
        /// Object name.
        object: String,
        /// Object instance id.
        instance_id: u32,
        /// What went wrong.
        message: String,
    },
    /// The robot configuration is invalid.
    #[error("invalid robot config: {0}")]
    Robot(String),
    /// A query got a non-finite pose or point.
    #[error("invalid query: {0}")]
    InvalidQuery(String),
}
