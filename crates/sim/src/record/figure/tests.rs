//! Tests of the figure module.

use super::*;
