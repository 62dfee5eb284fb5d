/* config.h for IPOPT 3.14 as built by scripts/build-ipopt.sh: what IPOPT's configure
   writes on x86_64 Linux with gfortran, reference LAPACK and sequential MUMPS. */
#define IPOPT_VERSION "3.14.16"
#define IPOPT_VERSION_MAJOR 3
#define IPOPT_VERSION_MINOR 14
#define IPOPT_VERSION_RELEASE 16
#define F77_FUNC(name,NAME) name ## _
#define F77_FUNC_(name,NAME) name ## _
#define IPOPT_LAPACK_FUNC(name,NAME) name ## _
#define IPOPT_LAPACK_FUNC_(name,NAME) name ## _
#define IPOPT_HAS_LAPACK 1
#define IPOPT_HAS_MUMPS 1
#define IPOPT_HAS_RAND 1
#define IPOPT_HAS_STD__RAND 1
#define IPOPT_HAS_DRAND48 1
#define IPOPT_HAS_VA_COPY 1
#define IPOPT_C_FINITE std::isfinite
#define IPOPT_CHECKLEVEL 0
#define IPOPT_VERBOSITY 0
#define HAVE_CFLOAT 1
#define HAVE_CMATH 1
#define HAVE_FLOAT_H 1
#define HAVE_MATH_H 1
#define HAVE_INTTYPES_H 1
#define HAVE_STDINT_H 1
#define HAVE_STDIO_H 1
#define HAVE_STDLIB_H 1
#define HAVE_STRINGS_H 1
#define HAVE_STRING_H 1
#define HAVE_SYS_STAT_H 1
#define HAVE_SYS_TYPES_H 1
#define HAVE_UNISTD_H 1
#define HAVE_VSNPRINTF 1
#define HAVE_DLFCN_H 1
#define STDC_HEADERS 1
#define SIZEOF_INT_P 8
#define IPOPTLIB_EXPORT
