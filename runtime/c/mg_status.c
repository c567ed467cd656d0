/* Descriptions of the status codes; see mg_status.h. */
#include "mg_status.h"

const char *mg_status_text(int status)
{
    switch (status) {
    case MG_OK: return "ok";
    case MG_E_INPUT: return "an input is NaN or infinite";
    case MG_E_OUTPUT: return "a result is NaN or infinite";
    case MG_E_ARGUMENT: return "invalid argument (NULL pointer, size or option out of range)";
    case MG_E_EVALUATION: return "a generated function failed (non-finite input or output)";
    case MG_E_NOT_CONVERGED: return "did not converge";
    case MG_E_SINGULAR: return "singular matrix";
    case MG_E_CONTACT_LOST: return "contact lost (a normal force would become <= 0)";
    case MG_E_STEP_TOO_SMALL: return "step size too small";
    default: return "unknown status";
    }
}
