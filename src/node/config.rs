//! The node's parameters are the `node:` section of the one params schema
//! ([`crate::app::params`]); this module names what the node reads of it and of the environment
//! (`ROS_DOMAIN_ID`, `RMW_IMPLEMENTATION`).

pub use crate::app::params::{
    Mapping, NodeParams, ServiceMappingParam, domain_id, domain_id_from_env,
};
