#define NNSTAB_P_POSITIVE @{mask_p_positive}ULL   /* bit i set: p[i] > 0 */
#define NNSTAB_P_NONNEG @{mask_p_nonneg}ULL   /* bit i set: p[i] >= 0 */
#define NNSTAB_PC_POSITIVE @{mask_pc_positive}ULL   /* the same for the controller's p */
#define NNSTAB_PC_NONNEG @{mask_pc_nonneg}ULL

enum { NNSTAB_OK = 0, NNSTAB_NONFINITE = 1, NNSTAB_DIVERGED = 2, NNSTAB_RANGE = 3, NNSTAB_BAD_LAW = 4 };
