"""Detector evaluation: annotated image sets (VisDrone, YOLO, COCO, VOC), CM/CR/Q and AP@0.5, PR plots."""
