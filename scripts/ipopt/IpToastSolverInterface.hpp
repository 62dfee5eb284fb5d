// toast-rt's linear solver for IPOPT: a SparseSymLinearSolverInterface whose work is
// done by Rust (the toast-kkt crate, through toast-solver), reached through a table of
// C function pointers that the Rust side registers once per process.
//
// Why a table and not extern symbols: libipopt.a is linked before the Rust code that
// would define them, and a registered table needs no link order, nor any Rust symbol in
// IPOPT. Selected by `linear_solver faer`; if nothing was registered, IPOPT reports the
// option as unavailable.
#ifndef __IPTOASTSOLVERINTERFACE_HPP__
#define __IPTOASTSOLVERINTERFACE_HPP__

#include "IpSparseSymLinearSolverInterface.hpp"

extern "C" {
/// What the Rust side provides. Every function is called on the thread that runs the
/// IPOPT solve; `handle` is what `create` returned and is passed to no other instance.
typedef struct ToastLinearSolverVTable
{
   /// A new solver; NULL on failure.
   void* (*create)(void);
   /// Frees a handle from `create` (called once per handle).
   void (*destroy)(void* handle);
   /// The structure: IPOPT's triplets, 1-based, `nonzeros` entries of one triangle,
   /// duplicates allowed (summed). 0 on success.
   int (*analyze)(void* handle, int dim, int nonzeros, const int* rows, const int* cols);
   /// Factorizes the values (one per triplet, in their order). `expected_neg` is the number of negative
   /// eigenvalues IPOPT expects (its constraint count, the last rows). Writes the number
   /// of negative pivots. 0 success, 1 singular, 2 fatal.
   int (*factor)(void* handle, const double* values, int expected_neg, int* neg);
   /// Solves for `nrhs` right-hand sides of length dim, stored one after the other,
   /// in place. 0 success, 1 too inaccurate (the matrix is numerically singular),
   /// 2 fatal.
   int (*solve)(void* handle, int nrhs, double* rhs);
   /// Makes the next factorization more accurate; 1 if it could.
   int (*increase_quality)(void* handle);
} ToastLinearSolverVTable;

/// Registers the table (copied); a later call replaces it. Not thread-safe against
/// solves running at the same time: call it before the first solve.
void toast_ipopt_set_linear_solver(const ToastLinearSolverVTable* table);

/// 1 once a table is registered.
int toast_ipopt_has_linear_solver(void);
}

namespace Ipopt
{

class ToastSolverInterface: public SparseSymLinearSolverInterface
{
public:
   ToastSolverInterface();
   virtual ~ToastSolverInterface();

   bool InitializeImpl(const OptionsList& options, const std::string& prefix);
   ESymSolverStatus InitializeStructure(Index dim, Index nonzeros, const Index* ia, const Index* ja);
   Number* GetValuesArrayPtr();
   ESymSolverStatus MultiSolve(bool new_matrix, const Index* ia, const Index* ja, Index nrhs, Number* rhs_vals,
                               bool check_NegEVals, Index numberOfNegEVals);
   Index NumberOfNegEVals() const;
   bool IncreaseQuality();
   bool ProvidesInertia() const
   {
      return true;
   }
   /// Triplets: IPOPT's compressed formats rebuild a converter (a sort of every entry)
   /// at the start of every solve; the Rust side converts once per structure.
   EMatrixFormat MatrixFormat() const
   {
      return Triplet_Format;
   }

   static bool Available();

private:
   ToastSolverInterface(const ToastSolverInterface&);
   void operator=(const ToastSolverInterface&);

   void* handle_;
   Index dim_;
   Index nonzeros_;
   Number* values_;
   Index negevals_;
};

} // namespace Ipopt
#endif
