// See IpToastSolverInterface.hpp.
#include "IpToastSolverInterface.hpp"
#include "IpIpoptData.hpp"

static ToastLinearSolverVTable toast_table;
static int toast_table_set = 0;

extern "C" void toast_ipopt_set_linear_solver(const ToastLinearSolverVTable* table)
{
   if( table != NULL && table->create && table->destroy && table->analyze && table->factor && table->solve &&
         table->increase_quality )
   {
      toast_table = *table;
      toast_table_set = 1;
   }
}

extern "C" int toast_ipopt_has_linear_solver(void)
{
   return toast_table_set;
}

namespace Ipopt
{

bool ToastSolverInterface::Available()
{
   return toast_table_set != 0;
}

ToastSolverInterface::ToastSolverInterface()
   : handle_(NULL), dim_(0), nonzeros_(0), values_(NULL), negevals_(-1)
{ }

ToastSolverInterface::~ToastSolverInterface()
{
   if( handle_ != NULL )
   {
      toast_table.destroy(handle_);
   }
   delete[] values_;
}

bool ToastSolverInterface::InitializeImpl(const OptionsList& /*options*/, const std::string& /*prefix*/)
{
   if( !Available() )
   {
      return false;
   }
   if( handle_ == NULL )
   {
      handle_ = toast_table.create();
   }
   return handle_ != NULL;
}

ESymSolverStatus ToastSolverInterface::InitializeStructure(Index dim, Index nonzeros, const Index* rows, const Index* cols)
{
   if( HaveIpData() )
   {
      IpData().TimingStats().LinearSystemSymbolicFactorization().Start();
   }
   int status = handle_ == NULL ? 2 : toast_table.analyze(handle_, dim, nonzeros, rows, cols);
   if( HaveIpData() )
   {
      IpData().TimingStats().LinearSystemSymbolicFactorization().End();
   }
   if( status != 0 )
   {
      return SYMSOLVER_FATAL_ERROR;
   }
   delete[] values_;
   values_ = new Number[nonzeros > 0 ? nonzeros : 1];
   dim_ = dim;
   nonzeros_ = nonzeros;
   negevals_ = -1;
   return SYMSOLVER_SUCCESS;
}

Number* ToastSolverInterface::GetValuesArrayPtr()
{
   return values_;
}

ESymSolverStatus ToastSolverInterface::MultiSolve(bool new_matrix, const Index* /*ia*/, const Index* /*ja*/, Index nrhs,
      Number* rhs_vals, bool check_NegEVals, Index numberOfNegEVals)
{
   if( handle_ == NULL || values_ == NULL )
   {
      return SYMSOLVER_FATAL_ERROR;
   }
   if( new_matrix )
   {
      int neg = -1;
      if( HaveIpData() )
      {
         IpData().TimingStats().LinearSystemFactorization().Start();
      }
      int status = toast_table.factor(handle_, values_, numberOfNegEVals, &neg);
      if( HaveIpData() )
      {
         IpData().TimingStats().LinearSystemFactorization().End();
      }
      negevals_ = neg;
      if( status == 1 )
      {
         return SYMSOLVER_SINGULAR;
      }
      if( status != 0 )
      {
         return SYMSOLVER_FATAL_ERROR;
      }
      if( check_NegEVals && numberOfNegEVals != negevals_ )
      {
         return SYMSOLVER_WRONG_INERTIA;
      }
   }
   if( HaveIpData() )
   {
      IpData().TimingStats().LinearSystemBackSolve().Start();
   }
   int status = toast_table.solve(handle_, nrhs, rhs_vals);
   if( HaveIpData() )
   {
      IpData().TimingStats().LinearSystemBackSolve().End();
   }
   if( status == 1 )
   {
      return SYMSOLVER_SINGULAR;
   }
   return status == 0 ? SYMSOLVER_SUCCESS : SYMSOLVER_FATAL_ERROR;
}

Index ToastSolverInterface::NumberOfNegEVals() const
{
   return negevals_;
}

bool ToastSolverInterface::IncreaseQuality()
{
   return handle_ != NULL && toast_table.increase_quality(handle_) != 0;
}

} // namespace Ipopt
