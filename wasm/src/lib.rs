//! Browser bindings of hrc-core (see issue "Operator training page").
