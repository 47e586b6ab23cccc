/* folia: what the library exports.  libfolia is built with -fvisibility=hidden: the
 * functions declared FOL_API in the installed headers (include/folia/) are its whole
 * interface; everything else in src/ is internal and hidden from the shared library. */
#ifndef FOLIA_API_H
#define FOLIA_API_H

#if defined(__GNUC__)
#define FOL_API __attribute__((visibility("default")))
#else
#define FOL_API
#endif

#endif
