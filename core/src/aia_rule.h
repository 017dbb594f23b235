/*
 * Private to the aiactl core: one rule of a parameter check
 * (aia_ctrl_config_explain, aia_pneu_params_explain).
 */
#ifndef AIACTL_AIA_RULE_H
#define AIACTL_AIA_RULE_H

/* If cond fails: name the field and the rule through the caller's outputs
 * bad_field and reason (either may be NULL), and return status. */
#define AIA_RULE(cond, status, field, why) \
    do {                                   \
        if (!(cond)) {                     \
            if (bad_field != NULL) {       \
                *bad_field = (field);      \
            }                              \
            if (reason != NULL) {          \
                *reason = (why);           \
            }                              \
            return (status);               \
        }                                  \
    } while (0)

#endif /* AIACTL_AIA_RULE_H */
