//! Sader's hydrodynamic function and the fluid-loaded natural frequency (docs/method.md eq. 43).
