//! The vehicle's surroundings: the Gauss–Markov ocean current of Eq. 25 ([`current`]).

pub mod current;
