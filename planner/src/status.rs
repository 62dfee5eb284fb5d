//! IPOPT's return statuses, by their IPOPT names: pure data, so that every crate (the
//! solver that produces them, the datasets and the wire that store their codes, the
//! trainer and the simulator that read them) asks one definition what "solved" means.

use std::fmt;
use std::str::FromStr;

macro_rules! statuses {
    ($($variant:ident = $code:expr, $name:literal;)*) => {
        /// How a solve ended: IPOPT's `ApplicationReturnStatus`, and toast-rt's own:
        /// `Screened_Infeasible` (not solved, a necessary condition of feasibility failed,
        /// [`Nlp::infeasibility`](crate::Nlp::infeasibility)) and `Outrun_By_Another_Start`
        /// (stopped because a solve of the same problem from another start converged
        /// first: a portfolio's loser).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum SolveStatus {
            $(
                #[doc = concat!("`", $name, "` (code ", stringify!($code), ").")]
                $variant,
            )*
        }

        impl SolveStatus {
            /// Every status.
            pub const ALL: &'static [SolveStatus] = &[$(SolveStatus::$variant),*];

            /// IPOPT's name, as written in solution files.
            pub fn name(self) -> &'static str {
                match self { $(SolveStatus::$variant => $name),* }
            }

            /// IPOPT's numeric code (stable: used in dataset files).
            pub fn code(self) -> i32 {
                match self { $(SolveStatus::$variant => $code),* }
            }

            /// The status of an IPOPT code; unknown codes are `Internal_Error`.
            pub fn from_code(code: i32) -> Self {
                match code { $($code => SolveStatus::$variant,)* _ => SolveStatus::InternalError }
            }
        }
    };
}

statuses! {
    SolveSucceeded = 0, "Solve_Succeeded";
    SolvedToAcceptableLevel = 1, "Solved_To_Acceptable_Level";
    InfeasibleProblemDetected = 2, "Infeasible_Problem_Detected";
    SearchDirectionBecomesTooSmall = 3, "Search_Direction_Becomes_Too_Small";
    DivergingIterates = 4, "Diverging_Iterates";
    UserRequestedStop = 5, "User_Requested_Stop";
    FeasiblePointFound = 6, "Feasible_Point_Found";
    MaximumIterationsExceeded = -1, "Maximum_Iterations_Exceeded";
    RestorationFailed = -2, "Restoration_Failed";
    ErrorInStepComputation = -3, "Error_In_Step_Computation";
    MaximumCpuTimeExceeded = -4, "Maximum_CpuTime_Exceeded";
    MaximumWallTimeExceeded = -5, "Maximum_WallTime_Exceeded";
    NotEnoughDegreesOfFreedom = -10, "Not_Enough_Degrees_Of_Freedom";
    InvalidProblemDefinition = -11, "Invalid_Problem_Definition";
    InvalidOption = -12, "Invalid_Option";
    InvalidNumberDetected = -13, "Invalid_Number_Detected";
    UnrecoverableException = -100, "Unrecoverable_Exception";
    NonIpoptExceptionThrown = -101, "NonIpopt_Exception_Thrown";
    InsufficientMemory = -102, "Insufficient_Memory";
    InternalError = -199, "Internal_Error";
    ScreenedInfeasible = 100, "Screened_Infeasible";
    Outrun = 101, "Outrun_By_Another_Start";
}

impl SolveStatus {
    /// Converged: `Solve_Succeeded` or `Solved_To_Acceptable_Level`.
    pub fn is_success(self) -> bool {
        matches!(self, SolveStatus::SolveSucceeded | SolveStatus::SolvedToAcceptableLevel)
    }

    /// The solve ran out of its time budget (IPOPT's `max_wall_time` or `max_cpu_time`):
    /// its point is the last iterate, not an optimum.
    pub fn is_out_of_time(self) -> bool {
        matches!(self, SolveStatus::MaximumWallTimeExceeded | SolveStatus::MaximumCpuTimeExceeded)
    }

    /// The solve reached its budget: its iteration limit or its time
    /// ([`is_out_of_time`](Self::is_out_of_time)). Its point is an iterate, which may
    /// still answer its cycle where it is feasible enough
    /// ([`Mission::iterate_tolerance`](crate::Mission::iterate_tolerance)).
    pub fn is_budget_stop(self) -> bool {
        self == SolveStatus::MaximumIterationsExceeded || self.is_out_of_time()
    }

    /// [`is_success`](Self::is_success) of a stored or received code.
    pub fn code_is_success(code: i32) -> bool {
        Self::from_code(code).is_success()
    }
}

impl fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A status name IPOPT does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown IPOPT status `{0}`")]
pub struct UnknownStatus(pub String);

impl FromStr for SolveStatus {
    type Err = UnknownStatus;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SolveStatus::ALL.iter().copied().find(|st| st.name() == s).ok_or_else(|| UnknownStatus(s.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_codes_round_trip() {
        for &s in SolveStatus::ALL {
            assert_eq!(SolveStatus::from_code(s.code()), s);
            assert_eq!(s.name().parse::<SolveStatus>(), Ok(s));
        }
        assert_eq!(SolveStatus::from_code(12345), SolveStatus::InternalError);
    }

    #[test]
    fn a_budget_stop_is_the_iteration_limit_or_the_time() {
        let budget: Vec<SolveStatus> = SolveStatus::ALL.iter().copied().filter(|s| s.is_budget_stop()).collect();
        assert_eq!(
            budget,
            [
                SolveStatus::MaximumIterationsExceeded,
                SolveStatus::MaximumCpuTimeExceeded,
                SolveStatus::MaximumWallTimeExceeded
            ]
        );
        assert!(budget.iter().all(|s| !s.is_success()));
    }
}
