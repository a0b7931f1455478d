/* Batch kernels over navservo_generated.h's functions (navservo.derive.batch).  Do not edit. */
#ifndef NAVSERVO_BATCH_H
#define NAVSERVO_BATCH_H
#include "navservo_generated.h"

#ifdef __cplusplus
extern "C" {
#endif

/* <function>_batch(n, arg, res): arg[0] and every res[j] hold n rows (none may be NULL), the
 * other inputs are shared by every row; bit-identical to calling <function> on each row. */
int navservo_prepare_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_sense_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_interaction_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_pose_from_image_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_mirror_pose_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_flip_pose_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_onboard_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_hold_onboard_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_base_onboard_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_posture_onboard_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_fixed_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_hold_fixed_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_base_fixed_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_unicycle_posture_fixed_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_blowup_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval4_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval6_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh4_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh6_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image4_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image6_rational_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_blowup_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval4_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_eval6_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh4_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_evalh6_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image4_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_image6_tan_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_image_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_model_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_model_from_image_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_pose_from_image_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_pose_from_model_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_interaction_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_law_batch(casadi_int n, const casadi_real **arg, casadi_real **res);
int navservo_se3_second_order_batch(casadi_int n, const casadi_real **arg, casadi_real **res);

#ifdef __cplusplus
}
#endif

#endif
